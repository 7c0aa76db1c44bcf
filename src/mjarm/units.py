"""The one conversion layer between the sources' units and SI.

The seed-000 thesis (Kalogiros 1987) works in the in-oz-s system: force in ounces (ozf), length in
inches, mass in oz·s²/in (printed "oz/in/sec²"), inertia in oz·in·s², torque in oz·in.  Everything
inside mjarm's MuJoCo models is SI; everything at the interface (tables, plots, CLI) is in the
source's units.  Each factor below is exact by definition of the units involved.
"""
from __future__ import annotations

LBF_N = 4.4482216152605          # 1 lbf in newtons (exact, by definition of the pound-force)
OZF_N = LBF_N / 16.0             # 1 ozf = 1/16 lbf = 0.27801385095378125 N
IN_M = 0.0254                    # 1 in = 0.0254 m (exact)

OZIN_NM = OZF_N * IN_M           # torque: 1 oz·in = 7.0615518e-3 N·m
OZS2_PER_IN_KG = OZF_N / IN_M    # mass: 1 oz·s²/in = 10.945427 kg
OZINS2_KGM2 = OZF_N * IN_M       # inertia: 1 oz·in·s² = 7.0615518e-3 kg·m²
OZINS_NMS = OZF_N * IN_M         # rotary damping: 1 oz·in·s/rad = 7.0615518e-3 N·m·s/rad
OZIN_PER_A_NM_PER_A = OZIN_NM    # torque constant: 1 oz·in/A = 7.0615518e-3 N·m/A
INPS2_MPS2 = IN_M                # acceleration: 1 in/s² = 0.0254 m/s²
