"""Every ``plots.<name>`` the package uses exists in :mod:`mjarm.plots` (a static scan: most figures
are drawn only by the long experiments of the report, so a missing helper would otherwise surface
there, at the end of a 10-minute run)."""
from __future__ import annotations

import re
from pathlib import Path

from mjarm import plots

SRC = Path(plots.__file__).resolve().parent


def test_every_plots_attribute_the_package_uses_exists():
    used = {}
    for path in SRC.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for name in re.findall(r"\bplots\.([A-Za-z_]\w*)", text):
            used.setdefault(name, path.relative_to(SRC).as_posix())
        for names in re.findall(r"from \.+plots import ([\w, ]+)", text):
            for name in (n.strip() for n in names.split(",")):
                used.setdefault(name, path.relative_to(SRC).as_posix())
    assert used, "the scan found no use of mjarm.plots"
    missing = {name: where for name, where in used.items() if not hasattr(plots, name)}
    assert not missing, f"used but not defined in mjarm.plots: {missing}"
