"""Section 7.2's 9th-degree trajectory: condition count, the stay, our closure, obstacle clearance."""
import math

import numpy as np

from mjarm.reference import pickplace as ref
from mjarm.systems import pickplace as pp

#: the 10×10 system is solved by least squares in double precision; the power basis up to t⁹ = 5⁹ ≈ 2e6
#: costs ~1e6 in condition, so 1e-8 rad is the round-off bound of the fit (observed 1.5e-10)
FIT_ATOL = 1e-8


def test_text_conditions_vs_coefficients():
    # section 7.2: "a 9th degree polynomial ... to accommodate the 8 constraints": 10 coefficients, 8 conditions
    eight = ref.solve_conditions(ref.printed_conditions(boundary=False))
    assert eight["n_conditions"] == 8 and eight["n_coefficients"] == 10 and eight["rank"] == 8   # 2 free
    # with the stated start/end conditions the system is over-determined and inconsistent
    twelve = ref.solve_conditions(ref.printed_conditions())
    assert twelve["n_conditions"] == 12 and twelve["rank"] == 10
    assert twelve["max_residual"] > 0.1
    # even with Table 5's t=1 and t=2 rows swapped (stay consistent) 12 conditions do not fit
    assert ref.solve_conditions(ref.printed_conditions(swap_rows=True))["max_residual"] > 0.05


def test_table5_contradicts_the_stay():
    # Table 4: q(2) = q(3) (the 1-s stay, item 3); Table 5 as printed: q̇(2) = (1, 0.1, 0.1), q̇(3) = 0
    np.testing.assert_array_equal(ref.TABLE4_Q[1], ref.TABLE4_Q[2])
    assert np.all(ref.TABLE5_QD[1] != 0) and np.all(ref.TABLE5_QD[2] == 0)


def test_closure_satisfies_every_condition():
    traj = ref.Trajectory()
    for t, k, v in ref.closure_conditions():
        np.testing.assert_allclose(traj(t)[k], v, atol=FIT_ATOL)
    assert len(ref.closure_conditions()) == ref.DEGREE + 1


def test_a_polynomial_cannot_stay():
    # a polynomial constant on [2, 3] is constant everywhere; ours moves during the stay, by this much
    traj = ref.Trajectory()
    q = traj.sample(np.linspace(2, 3, 101))[0]
    dev = np.max(np.abs(q - ref.TABLE4_Q[1]), axis=0)
    assert np.all(dev > 1e-3)


def test_periodic_and_symmetric():
    traj = ref.Trajectory()
    t = np.linspace(0, 2.5, 51)
    qa, qda, qdda = traj.sample(t)
    qb, qdb, qddb = traj.sample(5.0 - t - 1e-12)
    # the conditions are symmetric about t = 2.5 s, so the unique solution is: q(t) = q(5 − t)
    np.testing.assert_allclose(qa, qb, atol=1e-7)
    np.testing.assert_allclose(qda, -qdb, atol=1e-6)
    # hence q̈ is continuous across cycles too
    np.testing.assert_allclose(traj(0.0)[2], traj(5.0 - 1e-9)[2], atol=1e-5)
    np.testing.assert_allclose(traj(7.3)[0], traj(2.3)[0], atol=1e-12)


def test_gripper_and_carton_clear_the_obstacle():
    traj = ref.Trajectory()
    q = traj.sample(np.linspace(0, 5, 1001))[0]
    xyz = ref.fk(q, 1, 1, 1)
    d = ref.point_box_distance(xyz, pp._obstacle_centre(), np.full(3, 0.1))
    assert d.min() > 0.9          # the gripper never comes within 0.9 m of the 0.2 m cube
    assert pp.carton_obstacle_clearance(n=101) > 0.2   # nor does the 1 × 1 × 0.5 m carton


def test_point_box_distance_closed_form():
    c, h = np.zeros(3), np.full(3, 0.1)
    np.testing.assert_allclose(ref.point_box_distance(np.array([[0.5, 0, 0], [0.4, 0.5, 0], [0, 0, 0]]), c, h),
                               [0.4, math.hypot(0.3, 0.4), 0.0], atol=1e-15)
