"""The report page in a real browser: headless Chromium must load every image and video.

A fake experiment (test-only system ``zz_fake_browser``) writes a figure and an OSMesa video with
:func:`mjarm.render.render_states`; ``reproduce`` writes the page and checks it in Chromium, saving
``screenshot.png`` beside the report.  The page's own JS marks images that fail to load
(``data-broken``); :func:`mjarm.report.check_page` dumps the DOM and also checks every relative link
names an existing file.  Without Chromium the test fails, unless ``MJARM_NO_BROWSER=1``.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from mjarm import registry, report
from mjarm.results import Comparison, ExperimentResult

pytestmark = pytest.mark.browser

SYS = "zz_fake_browser"
XML = """
<mujoco model="pendulum">
  <worldbody>
    <light name="top" pos="0 0 2"/>
    <geom name="floor" type="plane" size="1 1 0.1" rgba=".8 .8 .8 1"/>
    <camera name="side" pos="0 -1.2 0.5" xyaxes="1 0 0 0 0.3 1"/>
    <body name="link" pos="0 0 0.6">
      <joint name="hinge" axis="0 1 0"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.03" rgba=".8 .2 .2 1"/>
    </body>
  </worldbody>
</mujoco>
"""


def fake_with_media(ctx):
    import mujoco

    from mjarm import plots, render
    r = ExperimentResult(f"{SYS}.media", SYS, "Fake study with media", "Fig. 1")
    r.add(Comparison(f"{SYS}.media.x", "seed 998 (Fake 2001)", "Fig. 1", "x", "m", 1.0, 1.5, rtol=0.1))
    fig, ax = plots.new_figure()
    ax[0, 0].plot([0, 1], [1, 0], label="C")
    ax[0, 0].set_xlabel("t [s]")
    r.figure(plots.save(fig, ctx.out_dir / "line.png"), "Reproduces Fig. 1 of seed 998")
    if ctx.video:
        m = mujoco.MjModel.from_xml_string(XML)
        t = np.linspace(0.0, 0.3, 31)
        v = render.render_states(m, t, np.sin(10 * t)[:, None], ctx.out_dir / "videos" / "swing.mp4",
                                 camera="side", time_scale=1.0, label="fake", width=320, height=240)
        r.videos.append({"path": v["path"], "poster": v["poster"], "caption": "A swinging rod, real time"})
    return r


@pytest.fixture(scope="module")
def chromium():
    exe = report.find_chromium()
    if exe is None:
        if os.environ.get("MJARM_NO_BROWSER") == "1":
            pytest.skip("MJARM_NO_BROWSER=1 and no Chromium installed")
        pytest.fail("headless Chromium not found: install Debian's `chromium` package (or set MJARM_CHROMIUM); "
                    "set MJARM_NO_BROWSER=1 to skip the browser test deliberately")
    return exe


@pytest.fixture(scope="module")
def page(chromium, tmp_path_factory):
    """One report of the fake experiment, checked by ``reproduce`` itself in Chromium."""
    root = tmp_path_factory.mktemp("browser")
    with pytest.MonkeyPatch.context() as mp:
        (root / "no_errata").mkdir()
        mp.setenv("MJARM_ERRATA", str(root / "no_errata"))
        mp.setattr(report, "load_systems", dict)          # the fake only: no real system is imported
        registry.experiment(SYS, "media", title="fake media", reproduces="Fig. 1",
                            source="seed 998 (Fake 2001)", quick=True)(fake_with_media)
        try:
            doc = report.reproduce(root / "report", only=f"{SYS}.*", jobs=1, progress=False, browser=True)
        finally:
            registry.EXPERIMENTS.pop(f"{SYS}.media", None)
    return root / "report", doc


def test_page_loads_every_image_and_video(page):
    from PIL import Image
    out, doc = page
    pc = doc["summary"]["page_check"]
    assert pc["error"] is None, pc
    assert pc["state"] == "loaded"                      # the page's check script ran
    assert pc["broken"] == [] and pc["missing"] == [] and pc["dangling"] == []
    assert pc["images"] == 2                            # the figure and the video poster
    assert pc["videos"] == 1 and pc["videos_loaded"] == 1
    assert pc["ok"] is True
    shot = out / "screenshot.png"                       # saved beside the report
    assert pc["screenshot"] == str(shot.resolve()) and shot.is_file()
    img = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert img.std() > 5.0, "the screenshot is blank"


def test_check_fails_on_broken_image_and_missing_file(page, tmp_path):
    import shutil
    out = tmp_path / "copy"
    shutil.copytree(page[0], out)
    (out / SYS / "line.png").unlink()
    bad = report.check_page(out / "index.html")
    assert not bad.ok
    assert f"{SYS}/line.png" in bad.broken                          # marked by the page's own JS
    assert f"{SYS}/line.png" in bad.missing                         # and found missing on disk
    assert 'data-broken="1"' in bad.dom
    assert bad.images == 2 and bad.videos_loaded == 1               # the rest still loads
    # an in-page link to no anchor (an errata id no errata file defines) is caught too
    page_html = (out / "index.html").read_text()
    (out / "index.html").write_text(page_html.replace("</main>", '<a href="#E999-01">E999-01</a></main>'))
    assert report.check_page(out / "index.html").dangling == ["E999-01"]
