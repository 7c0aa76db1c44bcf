"""The models ship inside the wheel and the resolver finds them from an installed (non-editable) package."""
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_contains_models_and_resolver_finds_them(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path / "dist"), str(ROOT)], check=True)
    wheel = next((tmp_path / "dist").glob("mjarm-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for folder in sorted(p.name for p in (ROOT / "models").iterdir() if p.is_dir() and not p.name.startswith("_")):
        assert f"mjarm/mjcf/{folder}/scene.xml" in names, folder
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    out = subprocess.run([sys.executable, "-c", "from mjarm.models import model_path; print(model_path('rectangular_arm'))"],
                         env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"}, capture_output=True, text=True,
                         cwd=tmp_path, check=True)
    found = Path(out.stdout.strip())
    assert found.is_file() and str(found).startswith(str(site)), found
