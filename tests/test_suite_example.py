"""scripts/suite_example.py runs (quick mode): every task with a random and the source's policy, and a render."""
from __future__ import annotations

import importlib.util
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "osmesa")

from mjarm import suite  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "suite_example.py"


def test_suite_example_quick(tmp_path):
    spec = importlib.util.spec_from_file_location("suite_example", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--quick", "--out", str(tmp_path)])
    assert set(out) == {f"{d}/{t}" for d, t in suite.ALL_TASKS} | {"render"}
    for key, row in out.items():
        if key == "render":
            continue
        for name in ("random", "source policy"):
            assert row[name]["steps"] == mod.QUICK_STEPS and row[name]["ended"] == "time limit", (key, name)
            assert 0.0 <= row[name]["mean_reward"] <= 1.0
    video = Path(out["render"]["video"])
    assert video.is_file() and video.stat().st_size > 1000
    assert Path(out["render"]["poster"]).stat().st_size > 1000
    assert out["render"]["frames"] == 1 + mod.QUICK_STEPS // 5
