"""Seed 002: a single flexible link on an electrohydraulic rotary actuator (ERLS model).

Two models of the arm:

* **thesis** — the program's own one-shape-function ERLS model (eqs 2.1-2.2, App. A/B), its
  computed-torque controller on the total angle Φ = θ + V/L (eqs 3.1-3.12) and the inverse
  hydraulics (3.13): :mod:`mjarm.reference.flexible_erls` (numpy, no MuJoCo).
* **physical** — the 1 m double flat-bar steel beam in MuJoCo: a chain of rigid segments with
  hinge stiffness k = EI/ℓ (and stiffness-proportional damping) in the Hencky bar-chain layout
  (hinges at the centres of N equal cells, half cells at both ends), which converges as 1/N²
  where the naive layout (a hinge at the start of each segment) converges as 1/N; a tip body with
  the payload; the hub driven through :class:`~mjarm.systems.flexible_hydraulics.HydraulicServoDrive`.

Units: SI, valve current in mA.  Parameters with provenance: :data:`TABLE1`, :data:`PROGRAM`.
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import time
from pathlib import Path

from .. import render as _render  # noqa: F401  (sets MUJOCO_GL=osmesa before mujoco is first imported)
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from ..bench import BenchCase
from ..errors import NonFiniteStateError, ParameterError, check_count, check_finite_number, parse_number
from ..params import P, ParamSet, assign_to_sets, parse_assignments, refuse_override
from ..plots import AXIS_COLORS, COLORS, new_figure, save
from ..reference import flexible_beam as eb
from ..reference import flexible_erls as erls
from ..registry import ExperimentContext, System, experiment, register_system
from ..results import Comparison, ExperimentResult
from ..sim import Signal, StateGuard, control_callback, simulate
from .flexible_hydraulics import HydraulicParams, HydraulicServoDrive

SYSTEM = "flexible"
SOURCE = "seed 002 (single-link flexible manipulator, ERLS model, electrohydraulic actuator)"
S = "seed 002"
LOADS = (0.0, 2.115, 4.233)
LOAD_MAX_KG = 20.0      # the largest tip payload any entry point accepts (about 5x the thesis' largest)
EXAGGERATE_MAX = 50.0   # the largest bending exaggeration of a video (visual only; a bound, not physics)
DURATION_MAX_S = 60.0   # the longest simulated time any entry point accepts (12x the program's FINTIM, 5 s)
GAINS = ((2.0, 1.0), (4.0, 4.0), (8.0, 16.0))   # Table 3 (case 2 row lost in the OCR; Kp = Kv²/4)
G_PHYS = 9.80665

# ---------------------------------------------------------------------------------------------
# Parameters (as printed; to_si factor; where printed)
# ---------------------------------------------------------------------------------------------
TABLE1 = ParamSet("table1", [
    P("L", 0.9985, "m", 1, "m", f"{S}, Table 1 (arm length)", lo_open=True),
    P("t", 0.003175, "m", 1, "m", f"{S}, Table 1 (beam thickness, 1/8 in)", lo_open=True),
    P("w", 0.0762, "m", 1, "m", f"{S}, Table 1 (beam width, 3 in)", lo_open=True),
    P("d", 0.05715, "m", 1, "m", f"{S}, Table 1 (distance between the bars; horizontal, no effect on "
      "vertical bending)"),
    P("m_arm", 4.8565, "kg", 1, "kg", f"{S}, Table 1 (arm mass; the program's H11(1,1) = ρA = 4.856519 kg/m)",
      lo_open=True),
    P("E", 2.0e11, "N/m^2", 1, "Pa", f"{S}, Table 1 (OCR '20EIll'), App. B XINIT E=2.0D11", lo_open=True),
    P("rho", 7861.05, "kg/m^3", 1, "kg/m^3", f"{S}, Table 1, App. B MU", lo_open=True),
], description="Geometry and material of the physical arm")

PROGRAM = ParamSet("as-run", [
    P("ZI", 4.065e-10, "m^4", 1, "m^4", f"{S}, App. B XINIT 'ZI=4.065D-1' (OCR)",
      "reconstructed: two bars, 2·w·t³/12 = 4.0648e-10 m⁴ (E002-02)", lo_open=True),
    P("A", 6.17795e-4, "m^2", 1, "m^2", f"{S}, App. B XINIT A", "effective area; ρA = 4.8565 kg/m = H11(1,1)"),
    P("H11", 4.856519, "kg/m", 1, "kg/m", f"{S}, App. B FORM H11(1,1) (= ρA; H11(1,2) = −ρA/2, E002-03)"),
    P("XMR", 9.00011451, "kg", 1, "kg", f"{S}, App. B XINIT MR (rotor mass; enters nothing planar)"),
    P("XIR22", 0.02746713, "kg·m^2", 1, "kg·m^2", f"{S}, App. B FORM XIR(2,2)=XIR(3,3)",
      "rotor inertia about the hub axis = XIR(2,2)+XIR(3,3) = 0.05493426 kg·m²"),
    P("MX", 0.016785459, "kg·m", 1, "kg·m", f"{S}, App. B FORM XIL(1,2) (2.1151 kg load)"),
    P("IXX", 1.77679e-4, "kg·m^2", 1, "kg·m^2", f"{S}, App. B FORM XIL(2,2) (2.1151 kg load)"),
    P("IYY", 2.986791e-3, "kg·m^2", 1, "kg·m^2", f"{S}, App. B FORM XIL(3,3) (2.1151 kg load)"),
    P("ML", 2.1151, "kg", 1, "kg", f"{S}, App. B XINIT ML (printed run THESI9V(2.11kg))"),
    P("ITORQ", 44.55495051, "N·m", 1, "N·m", f"{S}, App. B XINIT ITORQ (initial torque, 2.1151 kg run)"),
    P("DM", 6.2271e-5, "m^3/rad", 1, "m^3/rad", f"{S}, App. B XINIT DM (motor displacement)", lo_open=True),
    P("TE", 0.9, "-", 1, "-", f"{S}, App. B XINIT TE (torque efficiency)", lo_open=True, hi=1.0),
    P("CTM", 3.7064772e-13, "m^3/(s·Pa)", 1, "m^3/(s·Pa)", f"{S}, App. B XINIT CTM (leakage)"),
    P("KV", 2.402953e-9, "m^3/(s·mA·Pa^0.5)", 1, "m^3/(s·mA·Pa^0.5)", f"{S}, App. B XINIT (OCR 'v=2.4oz9530-o9')",
      "valve sizing constant; current in mA (E002-01)", lo_open=True),
    P("PS", 1.37888e7, "Pa", 1, "Pa", f"{S}, App. B XINIT PS (2000 psi)", lo_open=True),
    P("VT", 3.05127e-4, "m^3", 1, "m^3", f"{S}, App. B XINIT VT", lo_open=True),
    P("BE", 690e6, "Pa", 1, "Pa", f"{S}, App. B XINIT BE (bulk modulus)", lo_open=True),
    P("POSO2", -0.146064149, "m", 1, "m", f"{S}, App. B XINIT POSO(2) (initial tip deflection, 2.1151 kg)", lo=None),
    P("C1", 0.515462194, "-", 1, "-", f"{S}, App. B COMMON/FCDATA", lo=None),
    P("C2", -0.205906794, "-", 1, "-", f"{S}, App. B COMMON/FCDATA", lo=None),
    P("A1P", 1.362220557, "-", 1, "-", f"{S}, App. B COMMON/FCDATA (= (sin β₁L+sinh β₁L)/(cos β₁L+cosh β₁L))"),
    P("A2P", 0.981867539, "-", 1, "-", f"{S}, App. B COMMON/FCDATA"),
    P("BETA1", 1.877920950, "1/m", 1, "1/m", f"{S}, App. B COMMON/FCDATA (= 1.875104069/L, eq. 2.8)"),
    P("BETA2", 4.701142847, "1/m", 1, "1/m", f"{S}, App. B COMMON/FCDATA (= 4.694091133/L, eq. 2.8)"),
    P("G", 9.8066, "m/s^2", 1, "m/s^2", f"{S}, App. B FORM G(3,1)"),
    P("DELT", 0.006, "s", 1, "s", f"{S}, App. B CONTROL DELT (METHOD ADAMS)", lo_open=True),
    P("FINTIM", 5.0, "s", 1, "s", f"{S}, App. B CONTROL FINTIM", lo_open=True),
    P("I_SAT", 15.0, "mA", 1e-3, "A", f"{S}, ch. IV.F (saturation at 15 milliamp)", lo_open=True),
    P("F_DAMP", 2.0, "Hz", 2 * math.pi, "rad/s", f"{S}, ch. IV.E ('fundamental frequency predicted to be 2 HZ')"),
], description="Constants of the App. B program (XINIT, FORM, FCDATA, CONTROL)")
#: every parameter set, for ``mjarm params flexible`` (Table 1 and the program are two halves, not alternatives)
PARAM_SETS = {"table1": TABLE1, "as-run": PROGRAM}

# Published numbers (Tables 2, 5, 6; ch. IV text)
TABLE2 = {0.0: 0.06111, 2.115: -0.14628, 4.233: -0.23155}                         # rad
TABLE5 = {0.0: (82.559, 84.041, 89.969), 2.115: (148.11, 155.64, 185.76), 4.233: (125.73, 139.68, 183.44)}
TABLE6 = {"step": 183.41, "planned": 106.58}                                      # N·m, 4.233 kg, Kp=16
SETTLING_TEXT = {1.0: 4.0, 4.0: 2.0, 16.0: 1.0}                                   # s, ch. IV.A


def program_constants(p: ParamSet = PROGRAM, t1: ParamSet = TABLE1) -> erls.ProgramConstants:
    """The reference's :class:`~mjarm.reference.flexible_erls.ProgramConstants` from the ParamSets
    (the reference may not import mjarm; a test proves its defaults equal these)."""
    return erls.ProgramConstants(
        L=t1.si("L"), A=p.si("A"), rho=t1.si("rho"), E=t1.si("E"), ZI=p.si("ZI"),
        rho_A_H11=p.si("H11"), Jr=2 * p.si("XIR22"), DM=p.si("DM"), TE=p.si("TE"),
        CTM=p.si("CTM"), KV=p.si("KV"), PS=p.si("PS"), VT=p.si("VT"), BE=p.si("BE"), ITORQ=p.si("ITORQ"),
        DELT=p.si("DELT"), ML_ref=p.si("ML"), MX_ref=p.si("MX"), Ixx_ref=p.si("IXX"), Iyy_ref=p.si("IYY"),
        f_damp_hz=p.v("F_DAMP"))


def hydraulic_params(p: ParamSet = PROGRAM) -> HydraulicParams:
    return HydraulicParams(K=p.si("KV"), Ps=p.si("PS"), Dm=p.si("DM"), Ctm=p.si("CTM"), Vt=p.si("VT"),
                           Be=p.si("BE"), eta=p.si("TE"), I_max=p.v("I_SAT"))


def tip_inertia(load_kg: float, p: ParamSet = PROGRAM) -> float:
    """Rotary inertia of the payload about the tip [kg·m²]: XIL(2,2)+XIL(3,3) (the printed run's steel
    plate, m·t²/3 + m·h²/12, E002-09) scaled by M_L/2.1151 (the program's as-run scaling)."""
    return (p.si("IXX") + p.si("IYY")) * load_kg / p.si("ML")


def payload_offset(p: ParamSet = PROGRAM) -> float:
    """Distance [m] of the payload's centre beyond the tip along the beam: XIL(1,2)/M_L (the plate's
    first moment; 7.936 mm, half the 5/8 in plate thickness to 1.5e-6 m).  The as-run scaling of XIL
    with the load keeps it the same for every payload."""
    return p.si("MX") / p.si("ML")


def payload_centroidal_inertia(load_kg: float, p: ParamSet = PROGRAM) -> float:
    """Rotary inertia [kg·m²] of the payload about its own centre: the tip value minus M e²
    (parallel axes)."""
    return tip_inertia(load_kg, p) - load_kg * payload_offset(p) ** 2


def euler_bernoulli_frequencies(load_kg: float, n: int = 3, beam: "Beam | None" = None) -> np.ndarray:
    """The reference's first ``n`` clamped frequencies [rad/s] of the physical arm with its payload
    (mass, centroidal inertia and offset of :func:`payload_offset`)."""
    beam = beam or Beam.from_params()
    return eb.clamped_tip_mass_frequencies(beam.EI, beam.rhoA, beam.L, load_kg,
                                           payload_centroidal_inertia(load_kg), n, e=payload_offset())


def euler_bernoulli_static_deflection(load_kg: float, beam: "Beam | None" = None) -> float:
    """The reference's linear static tip deflection [m, down] of the physical arm under gravity."""
    beam = beam or Beam.from_params()
    return eb.static_tip_deflection(beam.EI, beam.rhoA, beam.L, load_kg, G_PHYS, e=payload_offset())


@dataclasses.dataclass(frozen=True)
class Beam:
    """The physical beam in SI: EI from the two bar sections (Table 1), ρA = m_arm / L."""

    L: float
    EI: float
    rhoA: float
    Jr: float

    @classmethod
    def from_params(cls, t1: ParamSet = TABLE1, p: ParamSet = PROGRAM) -> "Beam":
        I = 2 * t1.si("w") * t1.si("t") ** 3 / 12.0
        return cls(L=t1.si("L"), EI=t1.si("E") * I, rhoA=t1.si("m_arm") / t1.si("L"), Jr=2 * p.si("XIR22"))


# ---------------------------------------------------------------------------------------------
# The physical arm in MuJoCo
# ---------------------------------------------------------------------------------------------
DEFAULT_N = 16
DEFAULT_LAYOUT = "hencky"
DEFAULT_ZETA_STRUCT = 0.01       # assumed structural damping ratio of the first clamped mode (steel)
TIMESTEP = 2e-4
TIMESTEP_MAX_S = 1e-2     # a bound against typos (50 × TIMESTEP, the program's DELT 6 ms rounded up), not a
#                          stability limit: the beam's stiff modes need steps far below it (TIMESTEP)
# The payload plate (E002-09): thickness 2e along the beam (its face at the tip), square side h from
# the program's XIL: J_c/M = (4e² + h²)/12 → h = 0.130176 m (5.125 in = 0.130175 m).
PAYLOAD_THICKNESS = 2 * payload_offset()
PAYLOAD_SIDE = math.sqrt(12 * payload_centroidal_inertia(1.0) - PAYLOAD_THICKNESS ** 2)
HUB_HEIGHT = 1.4


def segment_lengths(L: float, n: int, layout: str) -> tuple[float, list[float]]:
    """(root piece length, lengths of the n jointed pieces) for a layout."""
    if layout == "naive":
        return 0.0, [L / n] * n
    if layout == "hencky":
        ell = L / n
        return ell / 2, [ell] * (n - 1) + [ell / 2]
    raise ParameterError("layout", layout, "'hencky' or 'naive'")


def build_spec(*, n_segments: int = DEFAULT_N, layout: str = DEFAULT_LAYOUT, load_kg: float = 0.0,
               zeta_struct: float = DEFAULT_ZETA_STRUCT, timestep: float = TIMESTEP,
               beam: Beam | None = None, gravity: bool = True) -> mujoco.MjSpec:
    """The flexible link as an :class:`mujoco.MjSpec` (the generator of models/flexible_link/).

    Hinge stiffness k = EI/ℓ (ℓ = L/N: the curvature of a cell lumped at its hinge); damping
    c = (2ζ/ω₁)·k, ω₁ the Euler-Bernoulli clamped first frequency with the payload.
    """
    n = check_count("n_segments", n_segments, lo=1, hi=200)      # a float: 2.7 used to build 2
    zeta_struct = check_finite_number("zeta_struct", zeta_struct, lo=0.0, hi=1.0)
    beam = beam or Beam.from_params()
    load_kg = check_finite_number("load", load_kg, lo=0.0, hi=LOAD_MAX_KG)
    root, pieces = segment_lengths(beam.L, n, layout)
    ell = beam.L / n
    k = beam.EI / ell
    w1 = euler_bernoulli_frequencies(load_kg, 1, beam)[0]
    c = 2 * zeta_struct / w1 * k
    t = TABLE1.si("t")
    width = 2 * TABLE1.si("w") / 2 + TABLE1.si("d")   # visual: both bars and the gap between them

    spec = mujoco.MjSpec()
    spec.modelname = "flexible_link"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0, 0, -G_PHYS if gravity else 0.0]
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.compiler.degree = False
    spec.add_material(name="steel", rgba=[0.55, 0.58, 0.62, 1])
    spec.add_material(name="load", rgba=[0.75, 0.35, 0.2, 1])
    spec.add_material(name="hub", rgba=[0.25, 0.3, 0.45, 1])

    wb = spec.worldbody
    base = wb.add_body(name="base", pos=[0, 0, HUB_HEIGHT])
    base.add_geom(name="pedestal", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.06, 0.08, HUB_HEIGHT / 2],
                  pos=[-0.09, 0, -HUB_HEIGHT / 2], material="hub", contype=0, conaffinity=0, mass=0)
    hub = base.add_body(name="hub")
    hub.add_joint(name="hub", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
    # rotor of the Hyd-Ro-Wrist: mass MR; a solid cylinder about the hub axis with ½ m r² = J_r
    r_rotor = math.sqrt(2 * beam.Jr / PROGRAM.si("XMR"))
    hub.add_geom(name="rotor", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r_rotor, 0.04, 0],
                 quat=[math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0], material="hub",
                 contype=0, conaffinity=0, mass=PROGRAM.si("XMR"))
    hub.add_site(name="hub_site", pos=[0, 0, 0], size=[0.01, 0, 0])
    parent = hub
    if root > 0:
        rb = hub.add_body(name="root")
        rb.add_geom(name="root_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[root / 2, width / 2, t / 2],
                    pos=[root / 2, 0, 0], mass=beam.rhoA * root, material="steel", contype=0, conaffinity=0)
        parent = rb
    offset = root                  # position of the next hinge in the parent's frame
    for i, li in enumerate(pieces, start=1):
        b = parent.add_body(name=f"seg{i}", pos=[offset, 0, 0])
        b.add_joint(name=f"flex{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0], stiffness=k, damping=c)
        b.add_geom(name=f"seg{i}_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[li / 2, width / 2, t / 2],
                   pos=[li / 2, 0, 0], mass=beam.rhoA * li, material="steel", contype=0, conaffinity=0)
        parent = b
        offset = li
    tip = parent.add_body(name="tip", pos=[pieces[-1], 0, 0])
    # payload: the plate of XIL (E002-09), face at the tip: a box 2e thick along x, h × h across, its
    # centre e beyond the tip; M (4e² + h²)/12 = J_c, the program's rotary inertia about its centre
    tip.add_geom(name="payload", type=mujoco.mjtGeom.mjGEOM_BOX,
                 size=[PAYLOAD_THICKNESS / 2, PAYLOAD_SIDE / 2, PAYLOAD_SIDE / 2],
                 pos=[PAYLOAD_THICKNESS / 2, 0, 0], material="load", contype=0, conaffinity=0, mass=load_kg)
    tip.add_site(name="tip_site", pos=[0, 0, 0], size=[0.01, 0, 0])
    spec.add_actuator(name="hub_motor", target="hub", trntype=mujoco.mjtTrn.mjTRN_JOINT,
                      gear=[1, 0, 0, 0, 0, 0])
    spec.add_sensor(name="hub_angle", type=mujoco.mjtSensor.mjSENS_JOINTPOS, objname="hub",
                    objtype=mujoco.mjtObj.mjOBJ_JOINT)
    spec.add_sensor(name="tip_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objname="tip_site",
                    objtype=mujoco.mjtObj.mjOBJ_SITE)
    spec.add_key(name="home", qpos=[0.0] * (1 + n), qvel=[0.0] * (1 + n), ctrl=[0.0])
    return spec


def write_model_files(directory: Path | None = None) -> Path:
    """Write models/flexible_link/flexible_link.xml from :func:`build_spec` (defaults)."""
    from ..models import models_dir
    directory = Path(directory or models_dir() / "flexible_link")
    xml = build_spec().to_xml()
    header = ("<!-- Generated by mjarm.systems.flexible.write_model_files() from build_spec() defaults:\n"
              f"     Hencky bar chain, N = {DEFAULT_N}, payload 0 kg. SI units; see README.md for every number. -->\n")
    path = directory / "flexible_link.xml"
    path.write_text(header + xml)
    return path


def set_payload(spec: mujoco.MjSpec, load_kg: float) -> mujoco.MjSpec:
    """MjSpec edit: payload mass and rotary inertia of the tip body."""
    load_kg = check_finite_number("load", load_kg, lo=0.0, hi=LOAD_MAX_KG)
    spec.geom("payload").mass = load_kg
    return spec


def physical_model(load_kg: float = 0.0, *, n_segments: int = DEFAULT_N, layout: str = DEFAULT_LAYOUT,
                   zeta_struct: float = DEFAULT_ZETA_STRUCT, timestep: float = TIMESTEP,
                   gravity: bool = True, from_file: bool | None = None, beam: Beam | None = None) -> mujoco.MjModel:
    """Compiled physical arm.  The default discretisation is loaded from models/flexible_link/
    (scene.xml) and edited through MjSpec; other discretisations, and a ``beam`` other than Table 1's,
    are generated by build_spec."""
    from ..models import compile_spec, load_spec
    default = (n_segments == DEFAULT_N and layout == DEFAULT_LAYOUT and zeta_struct == DEFAULT_ZETA_STRUCT
               and (beam is None or beam == Beam.from_params()))
    if from_file is None:
        from_file = default
    elif from_file and not default:
        raise ParameterError("from_file", from_file, "False or None with a discretisation, damping or beam other "
                             "than the file's (the file holds the defaults)")
    if from_file:
        spec = load_spec("flexible_link")
        set_payload(spec, load_kg)
        # the file's joint damping is for the 0 kg payload; rescale to the payload's ω₁ (MjSpec edit)
        w1 = euler_bernoulli_frequencies(load_kg, 1)[0]
        for j in spec.joints:
            if j.name.startswith("flex"):
                j.damping = 2 * zeta_struct / w1 * j.stiffness
        spec.option.timestep = timestep
        if not gravity:
            spec.option.gravity = [0, 0, 0]
    else:
        spec = build_spec(n_segments=n_segments, layout=layout, load_kg=load_kg, zeta_struct=zeta_struct,
                          timestep=timestep, gravity=gravity, beam=beam)
    return compile_spec(spec)


def flex_dofs(model: mujoco.MjModel) -> np.ndarray:
    return np.array([model.jnt_dofadr[j] for j in range(model.njnt) if model.joint(j).name.startswith("flex")])


def clamped_linearization(model: mujoco.MjModel):
    """(M, K, f_g, Jz): hub locked, at q = 0: mass and stiffness of the flex DOFs, gravity
    generalized force and the tip's vertical Jacobian row (shape (n,))."""
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    nv = model.nv
    Mf = np.zeros((nv, nv))
    mujoco.mj_fullM(model, d, Mf)
    idx = flex_dofs(model)
    K = np.diag([model.jnt_stiffness[model.dof_jntid[i]] for i in idx])
    jacp = np.zeros((3, nv))
    mujoco.mj_jacSite(model, d, jacp, None, model.site("tip_site").id)
    return Mf[np.ix_(idx, idx)], K, -d.qfrc_bias[idx].copy(), jacp[2, idx].copy()


def clamped_frequencies(model: mujoco.MjModel, n: int = 3) -> np.ndarray:
    """First n natural frequencies [rad/s] with the hub locked (no gravity stiffness)."""
    from scipy.linalg import eigh
    M, K, _, _ = clamped_linearization(model)
    w2 = eigh(K, M, eigvals_only=True)
    return np.sqrt(np.sort(w2)[:n])


def linear_static_deflection(model: mujoco.MjModel) -> float:
    """Linear static tip deflection [m, positive down] under gravity, hub locked at θ = 0."""
    M, K, f, Jz = clamped_linearization(model)
    q = np.linalg.solve(K, f)
    return float(-Jz @ q)


def static_equilibrium(model: mujoco.MjModel, hub_angle: float = 0.0, *, tol: float = 1e-12,
                       maxiter: int = 200) -> mujoco.MjData:
    """Nonlinear static equilibrium of the flex joints with the hub held at ``hub_angle``
    (fixed point q = −K⁻¹·bias(q)); returns data with qvel = 0 and the hub's gravity torque in
    ``qfrc_bias[0]``."""
    d = mujoco.MjData(model)
    idx = flex_dofs(model)
    k = np.array([model.jnt_stiffness[model.dof_jntid[i]] for i in idx])
    hub_q = model.jnt_qposadr[model.joint("hub").id]
    d.qpos[hub_q] = hub_angle
    for _ in range(maxiter):
        mujoco.mj_forward(model, d)
        qn = -d.qfrc_bias[idx] / k
        err = np.max(np.abs(qn - d.qpos[idx]))
        d.qpos[idx] = qn
        if err < tol:
            break
    mujoco.mj_forward(model, d)
    return d


class TipCoordinates:
    """(θ, θ̇, V, V̇, Φ) of the physical arm in the thesis' coordinates (eq. 2.6), for one model.

    θ = hub angle (positive up); V = tip displacement normal to the hub line (the ERLS link; the
    program's shape function is clamped at the hub, ψ'(−L) = 0); Φ = θ + V/L.  The ids are looked up and
    the buffers allocated once: a controller calls it at every physics step.  ``L``: the link length of
    the run's Table 1 [m].  The kinematics are recomputed from ``data.qpos`` first (3 µs here): after
    ``mj_step`` the sites are those of the state before the step, so V would lag θ, θ̇ by one step.
    """

    def __init__(self, model: mujoco.MjModel, L: float | None = None):
        self.model = model
        hub = model.joint("hub").id
        self.hub_q, self.hub_v = int(model.jnt_qposadr[hub]), int(model.jnt_dofadr[hub])
        self.tip, self.hub_site = model.site("tip_site").id, model.site("hub_site").id
        self.L = TABLE1.si("L") if L is None else check_finite_number("L", L, lo=0.0, lo_open=True)
        self._jac = np.zeros((3, model.nv))
        self._v = np.zeros(3)

    def __call__(self, data: mujoco.MjData) -> tuple[float, float, float, float, float]:
        mujoco.mj_kinematics(self.model, data)          # the sites and the Jacobian at this qpos
        mujoco.mj_comPos(self.model, data)
        th, thd = float(data.qpos[self.hub_q]), float(data.qvel[self.hub_v])
        tip, hub = data.site_xpos[self.tip], data.site_xpos[self.hub_site]
        px, pz = float(tip[0] - hub[0]), float(tip[2] - hub[2])
        mujoco.mj_jacSite(self.model, data, self._jac, None, self.tip)
        np.dot(self._jac, data.qvel, out=self._v)
        c, s = math.cos(th), math.sin(th)
        V = -s * px + c * pz
        Vd = -s * float(self._v[0]) + c * float(self._v[2]) - thd * (c * px + s * pz)
        return th, thd, V, Vd, th + V / self.L


def tip_coordinates(model: mujoco.MjModel, data: mujoco.MjData, L: float | None = None):
    """(θ, θ̇, V, V̇, Φ) once (:class:`TipCoordinates`; a per-step caller keeps one of those)."""
    return TipCoordinates(model, L)(data)


# ---------------------------------------------------------------------------------------------
# Controllers on the physical arm (one call per physics step, before mj_step)
# ---------------------------------------------------------------------------------------------
class ThesisControllerPhysical:
    """The thesis controller (3.11) + inverse hydraulics (3.13) run on the MuJoCo arm.

    It measures θ, θ̇, V, V̇ on the MuJoCo arm, evaluates the ERLS model's coefficients (the
    program's model for the same payload), and commands the current of subroutine REC (its
    finite-difference rate uses the program's DELT = 0.006 s) through the hydraulic drive.
    """

    def __init__(self, drive: HydraulicServoDrive, erls_model: erls.ErlsModel, *, target: float, kv: float,
                 kp: float, phi_d_fn=None):
        self.drive, self.m, self.target, self.kv, self.kp = drive, erls_model, target, kv, kp
        self.phi_d_fn = phi_d_fn
        self.last = (0.0, 0.0)
        self._tip = None

    def reset(self, model, data):
        self._tip = TipCoordinates(model, self.m.c.L)

    def __call__(self, model, data):
        th, thd, V, Vd, _ = self._tip(data)
        phi_d = self.target if self.phi_d_fn is None else self.phi_d_fn(data.time)
        T = self.m.required_torque(th, thd, V, Vd, phi_d, self.kv, self.kp)[0]
        I = self.m.required_current(T, self.drive.PL, thd)
        self.last = (T, I)
        self.drive.apply(data, I)


def zv_shaper(omega: float, zeta: float, *, robust: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """ZV (or, ``robust``, ZVD) input shaper (Singer & Seering 1990): impulse times, amplitudes.

    ZVD: amplitudes (1, 2K, K²)/(1 + K)², times 0, π/ω_d, 2π/ω_d, K = exp(−ζπ/sqrt(1−ζ²));
    zero residual vibration and zero sensitivity to the frequency at ω.
    """
    omega = check_finite_number("omega", omega, lo=0.0, lo_open=True)
    zeta = check_finite_number("zeta", zeta, lo=0.0, hi=0.999)
    wd = omega * math.sqrt(1 - zeta * zeta)
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta * zeta))
    if robust:
        return np.array([0.0, math.pi / wd, 2 * math.pi / wd]), np.array([1.0, 2 * K, K * K]) / (1.0 + K) ** 2
    return np.array([0.0, math.pi / wd]), np.array([1.0, K]) / (1.0 + K)


def clamped_frequency_at(model: mujoco.MjModel, hub_angle: float) -> float:
    """First frequency [rad/s] with the hub locked at ``hub_angle``, linearised about the static
    (sagged) equilibrium there, gravity's geometric stiffness included."""
    from scipy.linalg import eig
    d = static_equilibrium(model, hub_angle)
    idx = flex_dofs(model)
    nv = model.nv
    Mf = np.zeros((nv, nv))
    mujoco.mj_fullM(model, d, Mf)
    Kf = np.zeros((len(idx), len(idx)))
    eps = 1e-6
    for a, i in enumerate(idx):
        f = []
        for sgn in (1, -1):
            dd = mujoco.MjData(model)
            dd.qpos[:] = d.qpos
            dd.qpos[model.jnt_qposadr[model.dof_jntid[i]]] += sgn * eps
            mujoco.mj_forward(model, dd)
            f.append(dd.qfrc_passive[idx] - dd.qfrc_bias[idx])
        Kf[:, a] = -(f[0] - f[1]) / (2 * eps)
    w2 = np.real(eig(Kf, Mf[np.ix_(idx, idx)], right=False))
    return float(np.sqrt(np.min(w2[w2 > 0])))


def quintic(s):
    """Rest-to-rest quintic (s³(10 − 15s + 6s²), its slope) of s clipped to [0, 1]; floats take a
    scalar path (the controller calls it at every step), arrays np.clip."""
    if isinstance(s, float):
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
    else:
        s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


class ShapedHubServo:
    """New controller: collocated hub servo through the valve, ZV-shaped quintic hub reference.

    * Hub target θ* such that the *static* tip angle θ* + V_s(θ*)/L equals the tip target (the
      gravity sag V_s from the MuJoCo model's static equilibrium).
    * Reference: quintic θ₀ → θ* over ``move_time``, convolved with a ZV shaper tuned to the
      clamped first mode ω₁ (the stiff hydraulic hub is nearly a clamp) → no residual vibration of
      mode 1 in the linear limit; modes 2-3 are above the reference's bandwidth.
    * Valve law: the servovalve is a flow source (2.9), so the current is the flow feedforward
      D_m θ̇_ref + C_tm P_L plus a hub position loop D_m k_θ (θ_ref − θ), minus a pressure
      feedback k_c (P_L − P_hold cos θ_ref) relative to the gravity-holding pressure, which damps the
      otherwise undamped hydraulic resonance (ω_h ≈ 60-140 rad/s; a position loop around an
      undamped resonance is unstable for any gain); all converted to current at the present P_L
      (inverse of 2.9).  Collocated and passive: no internal dynamics
      is left uncontrolled (cf. the thesis' Φ output, whose zero dynamics are unstable).
    """

    def __init__(self, drive: HydraulicServoDrive, *, theta0: float, theta_star: float, omega1: float,
                 hold_torque: float, move_time: float = 2.0, k_theta: float = 10.0, k_c: float = 1.2e-11,
                 zeta1: float = DEFAULT_ZETA_STRUCT, shaping: bool = True):
        self.drive = drive
        self.th0, self.th1, self.T = theta0, theta_star, move_time
        self.times, self.amps = zv_shaper(omega1, zeta1) if shaping else (np.array([0.0]), np.array([1.0]))
        self._impulses = tuple((float(ti), float(ai)) for ti, ai in zip(self.times, self.amps))
        self.k_theta, self.k_c = k_theta, k_c
        self.P_hold = drive.p.pressure_for_torque(hold_torque)

    def reference(self, t):
        """Shaped hub reference (θ_ref, θ̇_ref) at time t."""
        pos, vel = 0.0, 0.0
        for ti, ai in self._impulses:
            s, ds = quintic((float(t) - ti) / self.T)
            pos += ai * s
            vel += ai * ds / self.T
        return self.th0 + (self.th1 - self.th0) * pos, (self.th1 - self.th0) * vel

    @property
    def duration(self) -> float:
        return float(self.times[-1] + self.T)

    def reset(self, model, data):
        self.qadr = model.jnt_qposadr[model.joint("hub").id]

    def __call__(self, model, data):
        p = self.drive.p
        th = data.qpos[self.qadr]
        ref, vref = self.reference(data.time)
        PL = self.drive.PL
        # pressure feedback relative to the gravity-holding pressure at the reference angle: a
        # flow-pressure coefficient k_c that damps the hydraulic resonance (Merritt's ζ_h ∝ K_ce)
        P_ff = self.P_hold * math.cos(ref)
        Q = p.Dm * (vref + self.k_theta * (ref - th)) + p.Ctm * PL - self.k_c * (PL - P_ff)
        self.drive.apply(data, p.current_for_flow(Q, PL))


# ---------------------------------------------------------------------------------------------
# Running the physical arm
# ---------------------------------------------------------------------------------------------
@dataclasses.dataclass
class PhysicalRun:
    t: np.ndarray
    theta: np.ndarray
    V: np.ndarray
    phi: np.ndarray
    current: np.ndarray
    torque: np.ndarray
    PL: np.ndarray
    qpos: np.ndarray
    diverged_at: float | None = None
    meta: dict = dataclasses.field(default_factory=dict)
    current_commanded: np.ndarray | None = None     # what the controller asked for [mA], before the 15 mA clamp


def hub_angle_for_tip(model: mujoco.MjModel, tip_angle: float, L: float | None = None) -> float:
    """θ* with θ* + V_s(θ*)/L = tip_angle (static sag from the MuJoCo equilibrium), by secant; ``L``:
    the run's link length (default Table 1's)."""
    tip = TipCoordinates(model, L)

    def phi_of(th):
        return tip(static_equilibrium(model, th))[4]
    a, b = tip_angle, tip_angle + 0.05
    fa, fb = phi_of(a) - tip_angle, phi_of(b) - tip_angle
    for _ in range(30):
        if abs(fb) < 1e-12 or fb == fa:
            break
        a, b, fa = b, b - fb * (b - a) / (fb - fa), fb
        fb = phi_of(b) - tip_angle
    return b


def run_physical(load_kg: float, *, controller: str = "shaped", target: float = 1.0, kv: float | None = None,
                 kp: float | None = None, duration: float | None = None, saturate: bool = True,
                 record_every: int = 25, timestep: float = TIMESTEP, move_time: float | None = None,
                 shaping: bool | None = None, input: str | None = None, t1: ParamSet = TABLE1,
                 p: ParamSet = PROGRAM) -> PhysicalRun:
    """Move the physical MuJoCo arm from rest (static sag at θ = 0, P_L holding it).  ``t1``, ``p``: the
    Table 1 and program constants (beam, rotor, hydraulics, the thesis controller's model).

    ``controller="thesis"`` takes ``kv``, ``kp`` (default 8, 16) and ``input`` ("step" or "planned");
    ``"shaped"`` takes ``move_time`` (default 2 s) and ``shaping`` (default True).  A keyword of the other
    controller is refused rather than ignored.  A run that turns non-finite returns with ``diverged_at``
    set and the rest of its record NaN (the CLI turns that into exit 3)."""
    if controller not in ("thesis", "shaped"):
        raise ParameterError("controller", controller, "'thesis' or 'shaped'")
    other = ({"move_time": move_time, "shaping": shaping} if controller == "thesis"
             else {"kv": kv, "kp": kp, "input": input})
    for name, val in other.items():
        if val is not None:
            raise ParameterError(name, val, f"unset with controller={controller!r} (it does not read it)")
    load_kg = check_finite_number("load_kg", load_kg, lo=0.0, hi=LOAD_MAX_KG)
    target = check_finite_number("target", target, lo=-3.0, hi=3.0)
    timestep = check_finite_number("timestep", timestep, lo=0.0, lo_open=True, hi=TIMESTEP_MAX_S)
    if duration is not None:
        duration = check_finite_number("duration", duration, lo=timestep, hi=DURATION_MAX_S)   # one step
    if controller == "thesis":
        kv = check_finite_number("kv", 8.0 if kv is None else kv, lo=0.0, lo_open=True, hi=1e3)
        kp = check_finite_number("kp", 16.0 if kp is None else kp, lo=0.0, lo_open=True, hi=1e4)
        input = "step" if input is None else input
        if input not in ("step", "planned"):
            raise ParameterError("input", input, "'step' or 'planned'")
    else:
        move_time = check_finite_number("move_time", 2.0 if move_time is None else move_time, lo=0.05, hi=30.0)
        shaping = True if shaping is None else bool(shaping)
    model = physical_model(load_kg, timestep=timestep, beam=Beam.from_params(t1, p))
    d0 = static_equilibrium(model, 0.0)
    data = mujoco.MjData(model)
    data.qpos[:] = d0.qpos
    mujoco.mj_forward(model, data)
    hp = hydraulic_params(p)
    drive = HydraulicServoDrive(model, params=hp, saturate=saturate)
    hold = float(d0.qfrc_bias[model.jnt_dofadr[model.joint("hub").id]])
    drive.reset(data, hp.pressure_for_torque(hold))
    meta = {"load_kg": load_kg, "controller": controller, "target": target}
    if controller == "thesis":
        # eqs 3.1-3.12 as the text writes them (Lagrangian Coriolis sign), not XLMF's sign slip (E002-16)
        m = erls.ErlsModel(load_kg, program_constants(p, t1), load_coriolis="physical")
        phi0 = tip_coordinates(model, data, t1.si("L"))[4]
        fn = None if input == "step" else (lambda t: float(erls.planned_input(t, phi0, target)))
        ctl = ThesisControllerPhysical(drive, m, target=target, kv=kv, kp=kp, phi_d_fn=fn)
        duration = 5.0 if duration is None else duration
        meta.update(kv=kv, kp=kp)
    elif controller == "shaped":
        th_star = hub_angle_for_tip(model, target, t1.si("L"))
        w1 = clamped_frequency_at(model, th_star)
        ctl = ShapedHubServo(drive, theta0=0.0, theta_star=th_star, omega1=w1, move_time=move_time,
                             shaping=shaping, hold_torque=hold)
        duration = ctl.duration + 2.0 if duration is None else duration
        meta.update(theta_star=th_star, omega1=w1, move_time=move_time, shaping=shaping,
                    move_end=ctl.duration)
    tip = TipCoordinates(model, t1.si("L"))
    signals = {
        "tip": Signal(lambda m, d: np.array(tip(d)), "rad, rad/s, m, m/s, rad"),
        "current": Signal(lambda m, d: drive.current, "mA"),
        "current_commanded": Signal(lambda m, d: drive.commanded, "mA"),
        "torque": Signal(lambda m, d: d.ctrl[0], "N·m"),
        "PL": Signal(lambda m, d: drive.PL, "Pa"),
        "qpos": Signal(lambda m, d: d.qpos.copy(), "rad"),
    }
    try:
        tr = simulate(model, data, ctl, duration=duration, signals=signals, record_every=record_every,
                      system=SYSTEM, meta=meta)
    except NonFiniteStateError as exc:
        nan = np.full(1, np.nan)
        return PhysicalRun(t=np.array([exc.time_s]), theta=nan, V=nan, phi=nan, current=nan, torque=nan, PL=nan,
                           qpos=np.full((1, model.nq), np.nan), diverged_at=exc.time_s, meta=meta,
                           current_commanded=nan)
    tip = tr["tip"]
    return PhysicalRun(t=tr.t, theta=tip[:, 0], V=tip[:, 2], phi=tip[:, 4], current=tr["current"],
                       torque=tr["torque"], PL=tr["PL"], qpos=tr["qpos"], diverged_at=None, meta=meta,
                       current_commanded=tr["current_commanded"])


def motion_metrics(t, y, target, *, after: float = 0.0, band: float = 0.02) -> dict:
    """Settling time (2 % of the move), overshoot and residual vibration after ``after``."""
    y = np.asarray(y)
    move = abs(target - y[0])
    ts = erls.settling_time(t, y, target, band=band, relative_to=move)
    sel = t >= after
    resid = float(np.max(np.abs(y[sel] - target))) if np.any(sel) else math.nan
    return {"settling_time_s": ts, "residual_after_move_rad": resid,
            "overshoot_rad": float(max(0.0, np.max((y - target) * np.sign(target - y[0]))))}


# ---------------------------------------------------------------------------------------------
# Linear analysis: zeros of τ → Φ on the physical arm (why computed torque on Φ fails)
# ---------------------------------------------------------------------------------------------
def linear_plant(model: mujoco.MjModel, hub_angle: float = 0.0, L: float | None = None):
    """(A, B, C_phi, C_theta) of the MuJoCo arm linearised at its static equilibrium (torque input);
    ``L``: the link length in Φ = θ + V/L (default Table 1's)."""
    d = static_equilibrium(model, hub_angle)
    hub_dof = model.jnt_dofadr[model.joint("hub").id]
    d.ctrl[0] = d.qfrc_bias[hub_dof]
    mujoco.mj_forward(model, d)
    nv = model.nv
    A = np.zeros((2 * nv, 2 * nv))
    B = np.zeros((2 * nv, model.nu))
    # continuous-time from finite differences of the dynamics (qacc)
    eps = 1e-6

    def qacc(qpos, qvel, ctrl):
        dd = mujoco.MjData(model)
        dd.qpos[:], dd.qvel[:], dd.ctrl[:] = qpos, qvel, ctrl
        mujoco.mj_forward(model, dd)
        return dd.qacc.copy()

    q0, v0, u0 = d.qpos.copy(), d.qvel.copy(), d.ctrl.copy()
    for i in range(nv):
        dq = np.zeros(nv)
        dq[i] = eps
        qp, qm = q0.copy(), q0.copy()
        mujoco.mj_integratePos(model, qp, dq, 1.0)
        mujoco.mj_integratePos(model, qm, -dq, 1.0)
        A[nv:, i] = (qacc(qp, v0, u0) - qacc(qm, v0, u0)) / (2 * eps)
        vp, vm = v0.copy(), v0.copy()
        vp[i] += eps
        vm[i] -= eps
        A[nv:, nv + i] = (qacc(q0, vp, u0) - qacc(q0, vm, u0)) / (2 * eps)
    A[:nv, nv:] = np.eye(nv)
    up, um = u0.copy(), u0.copy()
    up[0] += 1.0
    um[0] -= 1.0
    B[nv:, 0] = (qacc(q0, v0, up) - qacc(q0, v0, um)) / 2.0
    # output Φ = θ + V/L linearised numerically
    tip = TipCoordinates(model, L)

    def phi(qpos):
        dd = mujoco.MjData(model)
        dd.qpos[:] = qpos
        return tip(dd)[4]               # (TipCoordinates computes the kinematics at qpos itself)
    Cphi = np.zeros((1, 2 * nv))
    for i in range(nv):
        dq = np.zeros(nv)
        dq[i] = eps
        qp, qm = q0.copy(), q0.copy()
        mujoco.mj_integratePos(model, qp, dq, 1.0)
        mujoco.mj_integratePos(model, qm, -dq, 1.0)
        Cphi[0, i] = (phi(qp) - phi(qm)) / (2 * eps)
    Cth = np.zeros((1, 2 * nv))
    Cth[0, hub_dof] = 1.0
    return A, B, Cphi, Cth


def transmission_zeros(A, B, C) -> np.ndarray:
    """Invariant zeros of the SISO system (A, B, C, 0): generalized eigenvalues of the Rosenbrock pencil."""
    from scipy.linalg import eigvals
    n = A.shape[0]
    Mp = np.block([[A, B], [C, np.zeros((1, 1))]])
    Np = np.block([[np.eye(n), np.zeros((n, 1))], [np.zeros((1, n)), np.zeros((1, 1))]])
    z = eigvals(Mp, Np)
    # the pencil's infinite eigenvalues come out as huge finite numbers in floating point
    return z[np.isfinite(z) & (np.abs(z) < 1e6)]


def erls_zeros(load_kg: float) -> np.ndarray:
    """Zeros of τ → Φ of the thesis' ERLS model at rest: roots of B44 s² + Kn = 0."""
    m = erls.ErlsModel(load_kg)
    Mqq, Mqn, Mnq, Mnn, Kn, Fq, Fn = m.terms(0.0, 0.0, m.static_deflection(), 0.0)
    B44 = Mnn - Mnq / m.c.L
    return np.roots([B44, 0.0, Kn])


# ---------------------------------------------------------------------------------------------
# MuJoCo twin of the thesis' low-order ERLS model
# ---------------------------------------------------------------------------------------------
def erls_twin_spec(model_erls: erls.ErlsModel, *, timestep: float = 0.006) -> mujoco.MjSpec:
    """The program's 2-DOF ERLS model as MuJoCo bodies.

    A point mass m = Mnn = ρA∫ψ² + M_L on a slide joint ``V`` (normal to the link, stiffness Kn₀,
    damping c) at x_c = Mqn/Mnn on a hub body with inertia J₀ = Mqq(0) − m x_c² about the hinge
    ``theta``.  This reproduces Mqq(V) = Mqq(0) + Mnn V², Mqn = m x_c, Mnn, the Coriolis term
    2 Mnn V V̇ θ̇ and the centrifugal term Mnn θ̇² V of eqs 2.1-2.2 exactly.  Gravity is off in
    MuJoCo; the program's gravity generalized forces are applied through ``qfrc_applied``
    (:func:`erls_twin_gravity`), because the ψ-weighted moments (∫ψ, Λ₂) differ from a point mass's.
    """
    m = model_erls
    Mqq0, Mqn, _, Mnn, _, _, _ = m.terms(0.0, 0.0, 0.0, 0.0)
    xc = Mqn / Mnn
    J0 = Mqq0 - Mnn * xc * xc
    eps_I = 1e-10
    spec = mujoco.MjSpec()
    spec.modelname = "flexible_erls_twin"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = [0, 0, 0]
    spec.compiler.degree = False
    hub = spec.worldbody.add_body(name="erls_hub")
    hub.add_joint(name="theta", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
    hub.mass = 1.0
    hub.ipos = [0, 0, 0]
    hub.inertia = [J0 - eps_I, J0 - eps_I, J0 - eps_I]
    hub.explicitinertial = True
    tip = hub.add_body(name="erls_mass", pos=[xc, 0, 0])
    tip.add_joint(name="V", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], stiffness=m.K0,
                  damping=m.damping)
    tip.mass = Mnn
    tip.ipos = [0, 0, 0]
    tip.inertia = [eps_I, eps_I, eps_I]
    tip.explicitinertial = True
    spec.add_actuator(name="torque", target="theta", trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
    spec.add_key(name="home", qpos=[0.0, 0.0], qvel=[0.0, 0.0], ctrl=[0.0])
    return spec


def erls_twin_gravity(model_erls: erls.ErlsModel, th: float, V: float) -> np.ndarray:
    """The program's gravity generalized forces (Q_θ, Q_V) at (θ, V), shape (2,)."""
    m, G = model_erls, erls.G
    c, s = math.cos(th), math.sin(th)
    Qth = -G * c * (m.rhoA * m.Lam2 + m.load * m.c.L + m.MX) + G * s * V * (m.rhoA * m.I_psi + m.load)
    QV = -G * c * (m.rhoA * m.I_psi + m.load)
    return np.array([Qth, QV])


def erls_twin_forces(model_erls: erls.ErlsModel, th: float, thd: float, V: float, Vd: float) -> np.ndarray:
    """Everything of eqs 2.1-2.2 the twin's bodies do not produce, as ``qfrc_applied``: the program's
    gravity and, with ``load_coriolis="program"``, its non-Lagrangian payload Coriolis term
    (+2 M_L V V̇ θ̇ where the bodies give −2 M_L V V̇ θ̇, E002-16)."""
    q = erls_twin_gravity(model_erls, th, V)
    if model_erls.load_coriolis == "program":
        q[0] += 4.0 * model_erls.load * V * Vd * thd
    return q


def run_erls_twin(load_kg: float, *, kv: float, kp: float, target: float = 1.0, duration: float = 2.0,
                  timestep: float = 0.001):
    """Thesis controller (ideal torque) on the MuJoCo twin, evaluated at every RK4 stage through
    ``mjcb_control`` (as the numpy reference evaluates it).  Returns (t, Φ) arrays."""
    me = erls.ErlsModel(load_kg)
    model = erls_twin_spec(me, timestep=timestep).compile()
    data = mujoco.MjData(model)
    data.qpos[:] = [0.0, erls.table2_initial_deflection(load_kg)]
    L = me.c.L

    def cb(m, d):
        th, V = d.qpos
        thd, Vd = d.qvel
        d.qfrc_applied[:] = erls_twin_forces(me, th, thd, V, Vd)
        d.ctrl[0] = me.required_torque(th, thd, V, Vd, target, kv, kp)[0]

    n = int(round(duration / timestep))
    t, phi = np.empty(n + 1), np.empty(n + 1)
    guard = StateGuard(f"{SYSTEM} (ERLS twin)", model, data)
    with control_callback(cb):
        for k in range(n + 1):
            guard(k * timestep, max(k - 1, 0) * timestep)      # non-finite or MuJoCo-reset: stop, say when
            t[k], phi[k] = data.time, data.qpos[0] + data.qpos[1] / L
            if k < n:
                mujoco.mj_step(model, data)
    return t, phi


# ---------------------------------------------------------------------------------------------
# Experiments
# ---------------------------------------------------------------------------------------------
def _cmp(id_, figtab, quantity, unit, source_value, value, *, rtol=None, atol=None, errata=None, note=""):
    return Comparison(id=f"{SYSTEM}.{id_}", source=SOURCE, figure_or_table=figtab, quantity=quantity, unit=unit,
                      source_value=source_value, value=None if value is None else float(value), rtol=rtol,
                      atol=atol, errata=errata, note=note)


def _result(name, title, reproduces) -> ExperimentResult:
    return ExperimentResult(experiment=f"{SYSTEM}.{name}", system=SYSTEM, title=title, reproduces=reproduces)


def thesis_run(load, kv, kp, *, target=1.0, input="step", zeta=0.0, saturation=None, method="rk4", dt=None):
    m = erls.ErlsModel(load, zeta=zeta)
    return erls.simulate_thesis(m, target=target, kv=kv, kp=kp, input=input, saturation_mA=saturation,
                                method=method, dt=dt)


def _try_thesis(*a, **k):
    try:
        return thesis_run(*a, **k), None
    except (FloatingPointError, OverflowError) as exc:   # divergence only; a ValueError is a bug
        return None, str(exc)


TOL_TABLE5_NOLOAD = 1e-3   # the acceptance: Table 5 no-load row within 0.1 %
TOL_PRINTED = 5e-3         # other printed values: 0.5 % (5 significant digits printed, model-form differences)


@experiment(SYSTEM, "table5_noload", title="Table 5 no-load row: maximum required torque (thesis model)",
            reproduces="Table 5 (no load), Figs 4.1, 4.9", source=S, quick=True, cost_s=1.5)
def exp_table5_noload(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("table5_noload", "Maximum required torque, no load, 1 rad step", "Table 5 (no load)")
    runs = {}
    for (kv, kp), pub in zip(GAINS, TABLE5[0.0]):
        run = thesis_run(0.0, kv, kp)
        runs[kp] = run
        tmax = float(np.max(np.abs(run.torque_req)))
        r.add(_cmp(f"table5.0kg.kp{kp:g}", "Table 5", f"max required torque, 0 kg, Kp={kp:g}", "N·m", pub, tmax,
                   rtol=TOL_TABLE5_NOLOAD, note="RK4 at the program's DELT = 0.006 s; the maximum is at t = 0"))
    if ctx.plots:
        fig, ax = new_figure(1, 2, figsize=(9, 3.4))
        for i, (kp, run) in enumerate(runs.items()):
            ax[0, 0].plot(run.t, run.phi, color=AXIS_COLORS[i], label=f"Kp={kp:g}")
            ax[0, 1].plot(run.t, run.torque_req, color=AXIS_COLORS[i], label=f"Kp={kp:g}")
        ax[0, 0].set(xlabel="t [s]", ylabel="Φ [rad]", title="total angle (cf. Fig. 4.1)")
        ax[0, 1].set(xlabel="t [s]", ylabel="T_req [N·m]", title="required torque (cf. Fig. 4.9)")
        ax[0, 0].legend()
        r.figure(save(fig, Path(ctx.out_dir) / "flexible_table5_noload.png"),
                 "Thesis model, no load, 1 rad step: total angle (Fig. 4.1) and required torque (Fig. 4.9)")
    return r


@experiment(SYSTEM, "thesis_tables", title="Tables 2-6 and ch. IV numbers with the thesis' model",
            reproduces="Tables 2-6, Figs 4.1-4.26", source=S, cost_s=16.0)
def exp_thesis_tables(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("thesis_tables", "Tables 2-6 and ch. IV with the thesis' ERLS model", "Tables 2-6, Figs 4.1-4.26")
    c = erls.ProgramConstants()
    # Table 2: initial angles (reconstructed formula, E002-04)
    for load, pub in TABLE2.items():
        ours = erls.table2_initial_deflection(load, c) / c.L
        r.add(_cmp(f"table2.{load:g}kg", "Table 2", f"initial angle, {load:g} kg", "rad", pub, ours, rtol=5e-4,
                   errata="E002-04" if load == 0.0 else None,
                   note="5·ρAg/(48EI) + M_L g/(3EI) with L = 1, negative (down)"))
    r.add(_cmp("xinit.POSO2", "App. B XINIT POSO(2)", "initial tip deflection, 2.1151 kg", "m",
               PROGRAM.v("POSO2"), erls.table2_initial_deflection(2.1151, c), rtol=1e-4))
    m2 = erls.ErlsModel(2.1151)
    r.add(_cmp("xinit.ITORQ", "App. B XINIT ITORQ", "initial torque, 2.1151 kg", "N·m", PROGRAM.v("ITORQ"),
               m2.gravity_torque(), rtol=1e-3, errata="E002-07",
               note="the model's gravity torque at θ = 0 (ρA(L−½)g + (M_L L + M_x) g)"))
    # E002-07: ITORQ is the gravity torque of a unit-length arm with the load at 1 m, no M_x
    # (H11(1,1) = ρA printed to 7 digits, G to 5: agreement to ~1e-6 is all the printed digits allow)
    r.add(_cmp("xinit.ITORQ.unit_arm", "App. B XINIT ITORQ", "initial torque, 2.1151 kg: g·(ρA·1²/2 + M_L·1)",
               "N·m", PROGRAM.v("ITORQ"), erls.G * (PROGRAM.v("H11") / 2 + PROGRAM.v("ML")), rtol=2e-6,
               note="H11(1,1)/2 = 2.4282595 = −H11(1,2) of FORM; the unit-length convention of E002-03/04"))
    # Table 5 (all loads), Table 4 (ours: the OCR lost its numbers), settling times
    tab4 = {}
    for load in LOADS:
        for (kv, kp), pub in zip(GAINS, TABLE5[load]):
            run, err = _try_thesis(load, kv, kp)
            run_fine, err_fine = _try_thesis(load, kv, kp, dt=0.001)
            ours = None if run is None else float(np.max(np.abs(run.torque_req)))
            t0 = erls.ErlsModel(load).required_torque(0, 0, erls.table2_initial_deflection(load), 0, 1.0, kv, kp)[0]
            # the loaded rows are mismatches: E002-08 / E002-09 characterise them (the 2.115 kg row's
            # gain slope matches, its offset does not; the 4.233 kg run diverges) but no tested
            # hypothesis identifies what the thesis' runs did (experiment flexible.table5_hypotheses)
            why = ("E002-08: slope in Kp and maximum at t = 0 reproduced (E002-16), +4.589 N·m offset of unknown "
                   "cause" if load == 2.115 else
                   "E002-09: stable only with XLMF's Coriolis sign (E002-16); no tested variant gives the printed "
                   "value (experiment flexible.table5_hypotheses)")
            if load == 0.0:
                pass        # the no-load row is compared once, by flexible.table5_noload (same ids)
            else:
                r.add(_cmp(f"table5.{load:g}kg.kp{kp:g}", "Table 5", f"max required torque, {load:g} kg, Kp={kp:g}",
                       "N·m", pub, ours, rtol=TOL_PRINTED,
                       note=(f"{why}; T_req(t=0) = {t0:.3f}; " + (err or "") + (f"; dt=1 ms: {err_fine}" if err_fine
                             else f"; dt=1 ms: {np.max(np.abs(run_fine.torque_req)):.3f}"))))
            src = run if run is not None else run_fine
            if src is not None and load in (0.0, 2.115) or (src is not None and load == 4.233):
                ts = erls.settling_time(src.t, src.phi, 1.0, relative_to=1.0)
                tab4[f"{load:g}kg_kp{kp:g}"] = {"max_phi_dot": float(np.max(np.abs(src.phi_dot))),
                                               "max_phi_ddot": float(np.max(np.abs(src.phi_ddot))),
                                               "settling_2pct_s": ts,
                                               "max_current_mA": float(np.max(np.abs(src.current)))}
    r.metrics["table4_ours"] = tab4
    # settling-time definition: 4/sqrt(Kp) = 4/(ζ ωn) with ζ = 1
    for kp, pub in SETTLING_TEXT.items():
        wn = math.sqrt(kp)
        r.add(_cmp(f"settling.rule.kp{kp:g}", "ch. IV.A", f"settling time 4T, T = 1/sqrt(Kp), Kp={kp:g}", "s", pub,
                   4.0 / wn, rtol=1e-12, note="the thesis' definition t_s = 4/(ζωn), ζ = 1"))
        # the actual 2 % settling time of a critically damped loop from the no-load initial error
        e0 = 1.0 - TABLE2[0.0] * -1
        x = _critically_damped_settling(0.02 / e0) / wn
        run = thesis_run(0.0, 2 * wn, kp, dt=0.001, method="rk4")
        ideal = erls.simulate_thesis(erls.ErlsModel(0.0), kv=2 * wn, kp=kp, dt=0.001, method="rk4",
                                     hydraulics=False, duration=10.0)
        ts_ideal = erls.settling_time(ideal.t, ideal.phi, 1.0, relative_to=1.0)
        r.add(_cmp(f"settling.true.kp{kp:g}", "ch. IV.A", f"2 % settling time of Φ, 0 kg, Kp={kp:g}", "s", pub,
                   ts_ideal, rtol=0.05, errata="E002-05",
                   note=f"critically damped closed form {x:.3f} s; with the program's hydraulics "
                        f"{erls.settling_time(run.t, run.phi, 1.0, relative_to=1.0):.3f} s"))
    # Table 6: planned input, 4.233 kg, Kp = 16
    for inp, pub in TABLE6.items():
        run, err = _try_thesis(4.233, 8.0, 16.0, input=inp)
        if run is None:
            run, err2 = _try_thesis(4.233, 8.0, 16.0, input=inp, dt=0.001)
        ours = None if run is None else float(np.max(np.abs(run.torque_req)))
        r.add(_cmp(f"table6.{inp}", "Table 6", f"max required torque, {inp} input, 4.233 kg, Kp=16", "N·m", pub,
                   ours, rtol=TOL_PRINTED,
                   note="E002-09: stable only with XLMF's Coriolis sign (E002-16); no tested variant gives the "
                        "printed value (experiment flexible.table5_hypotheses); " + (err or "")))
    r.add(_cmp("table5_vs_table6", "Tables 5, 6", "Table 5 (4.233 kg, Kp=16) − Table 6 (step)", "N·m", 0.0,
               TABLE5[4.233][2] - TABLE6["step"], atol=1e-9, errata="E002-17",
               note="the same case printed twice with different values"))
    # 2 Hz: the fundamental frequency
    beam = Beam.from_params()
    f_eb = eb.clamped_tip_mass_frequencies(beam.EI, beam.rhoA, beam.L, 0.0, 0.0, 1)[0] / (2 * math.pi)
    m0 = erls.ErlsModel(0.0)
    f_erls_clamped = math.sqrt(m0.K0 / m0.Mnn) / (2 * math.pi)
    Mqq, Mqn, _, Mnn, Kn, _, _ = m0.terms(0, 0, 0, 0)
    f_erls_free = math.sqrt(Kn * Mqq / (Mqq * Mnn - Mqn ** 2)) / (2 * math.pi)
    r.add(_cmp("fundamental.eb", "ch. IV.E", "no-load fundamental frequency, Euler-Bernoulli clamped-free", "Hz",
               PROGRAM.v("F_DAMP"), f_eb, rtol=0.05, errata="E002-06"))
    r.add(_cmp("fundamental.erls_clamped", "ch. IV.E", "no-load frequency of the program's model, hub clamped",
               "Hz", PROGRAM.v("F_DAMP"), f_erls_clamped, rtol=0.05, errata="E002-06"))
    r.metrics["frequencies_hz"] = {"eb_clamped": f_eb, "erls_clamped": f_erls_clamped,
                                   "erls_hub_free_torque_off": f_erls_free}
    # damping case (Figs 4.20-4.23) and saturation (Figs 4.24-4.26): our numbers
    d0 = thesis_run(0.0, 2.0, 1.0)   # "position gain of 2": not in Table 3; Kp=1 (Kv=2) used, E002-10
    d5 = thesis_run(0.0, 2.0, 1.0, zeta=0.5)
    r.metrics["damping"] = {"zeta0_V_std_after_0.5s": float(np.std(d0.V[d0.t > 0.5])),
                            "zeta05_V_std_after_0.5s": float(np.std(d5.V[d5.t > 0.5])),
                            "zeta0_Vdot_std_after_0.5s": float(np.std(d0.V_dot[d0.t > 0.5])),
                            "zeta05_Vdot_std_after_0.5s": float(np.std(d5.V_dot[d5.t > 0.5])),
                            "zeta0_Tmax": float(np.max(np.abs(d0.torque_req))),
                            "zeta05_Tmax": float(np.max(np.abs(d5.torque_req)))}
    s_run, s_err = _try_thesis(4.233, 8.0, 16.0, saturation=15.0, dt=0.001)
    r.metrics["saturation_4.233kg_kp16"] = {"error": s_err} if s_run is None else {
        "phi_at_1s": float(np.interp(1.0, s_run.t, s_run.phi)),
        "max_current_mA": float(np.max(np.abs(s_run.current)))}
    # 4.233 kg from the model's own static equilibrium instead of Table 2's deflection (E002-09)
    eq = {}
    m4 = erls.ErlsModel(4.233)
    for (kv, kp) in GAINS:
        try:
            rr = erls.simulate_thesis(m4, kv=kv, kp=kp, method="rk4", V0=m4.static_deflection())
            eq[f"kp{kp:g}"] = float(np.max(np.abs(rr.torque_req)))
        except (FloatingPointError, OverflowError) as exc:   # divergence only; a ValueError is a bug
            eq[f"kp{kp:g}"] = str(exc)
    r.metrics["table5_4.233kg_from_model_equilibrium"] = eq
    # ... and with REC's valve drop taken at the present pressure (the mechanism of E002-09)
    ci = {}
    m4c = erls.ErlsModel(4.233, consistent_inverse=True)
    for (kv, kp) in GAINS:
        rr = erls.simulate_thesis(m4c, kv=kv, kp=kp, method="rk4")
        ci[f"kp{kp:g}"] = float(np.max(np.abs(rr.torque_req)))
    ci["planned_kp16"] = float(np.max(np.abs(erls.simulate_thesis(m4c, kv=8.0, kp=16.0, method="rk4",
                                                                  input="planned").torque_req)))
    r.metrics["table5_4.233kg_consistent_inverse"] = ci
    # the planned input's torque reduction where the program runs (2.115 kg, Kp = 16)
    st, pl = thesis_run(2.115, 8.0, 16.0), thesis_run(2.115, 8.0, 16.0, input="planned")
    r.metrics["planned_vs_step_2.115kg_kp16"] = {"step": float(np.max(np.abs(st.torque_req))),
                                                 "planned": float(np.max(np.abs(pl.torque_req))),
                                                 "settling_step_s": erls.settling_time(st.t, st.phi, 1.0, relative_to=1.0),
                                                 "settling_planned_s": erls.settling_time(pl.t, pl.phi, 1.0, relative_to=1.0)}
    r.metrics["model_static_deflection_m"] = {f"{ld:g}": erls.ErlsModel(ld).static_deflection() for ld in LOADS}
    r.notes.append("Table 4's numbers and Table 3's second row are lost in the OCR; ours are in metrics.")
    if ctx.plots:
        _plot_thesis_figs(ctx, r)
    return r


def _critically_damped_settling(eps: float) -> float:
    """x = ωn·t with (1 + x)·e^(−x) = eps."""
    from scipy.optimize import brentq
    return brentq(lambda x: (1 + x) * math.exp(-x) - eps, 1e-6, 60.0)


def _plot_thesis_figs(ctx, r):
    fig, ax = new_figure(2, 2, figsize=(9, 6))
    for i, load in enumerate((0.0, 2.115)):
        for j, (kv, kp) in enumerate(GAINS):
            run, _ = _try_thesis(load, kv, kp)
            if run is None:
                continue
            ax[0, i].plot(run.t, run.phi, color=AXIS_COLORS[j], label=f"Kv={kv:g}, Kp={kp:g}")
            ax[1, i].plot(run.t, run.current, color=AXIS_COLORS[j])
        ax[0, i].set(title=f"{load:g} kg: total angle (Figs 4.1-4.2)", ylabel="Φ [rad]")
        ax[1, i].set(title=f"{load:g} kg: required current (Figs 4.12-4.13)", ylabel="I [mA]", xlabel="t [s]")
    ax[0, 0].legend()
    r.figure(save(fig, Path(ctx.out_dir) / "flexible_thesis_responses.png"),
             "Thesis model, 1 rad step: total angle and required current (cf. Figs 4.1-4.2, 4.12-4.13)")


# ---------------------------------------------------------------------------------------------
# Figs 4.1-4.26 with the thesis' model, each from its own run (the OCR keeps one caption, Fig. 4.1;
# the rest are mapped from the ch. IV text; where the text is lost the mapping is marked inferred)
# ---------------------------------------------------------------------------------------------
# quantity -> (ThesisRun field, axis label)
_FIG_Q = {"phi": ("phi", "Φ [rad]"), "phid": ("phi_dot", "dΦ/dt [rad/s]"), "phidd": ("phi_ddot", "d²Φ/dt² [rad/s²]"),
          "torque": ("torque_req", "T_req [N·m]"), "current": ("current", "I_req [mA]"), "V": ("V", "V [m]"),
          "phi_d": ("phi_d", "Φ_d [rad]")}
_FIG_NAMES = {"phi": "total angle", "phid": "total-angle velocity", "phidd": "total-angle acceleration",
              "torque": "required torque", "current": "required current", "V": "tip deflection V",
              "phi_d": "desired angle"}
# number -> (quantity, case kind, load, source of the mapping)
THESIS_FIGURES = {
    "4.1": ("phi", "gains", 0.0, "caption in the OCR: 'Total Angle Response ( 0 kg )'"),
    "4.2": ("phi", "gains", 2.115, "text: 'Figures 4.1-4.3 show the movements of the end-point for all loading conditions'"),
    "4.3": ("phi", "gains", 4.233, "text, as Fig. 4.2"),
    "4.4": ("phid", "gains", 4.233, "text: 'Figures 4.4-4.5 show the total-angle velocity and total-angle acceleration ... 4.233 kg'"),
    "4.5": ("phidd", "gains", 4.233, "text, as Fig. 4.4"),
    "4.6": ("phi", "targets", 2.115, "text: '1 radian and 1.5 radian with the position gain of 4, the velocity gain of 4 and 2.115 kg'"),
    "4.7": ("phid", "targets", 2.115, "text: 'Figures 4.7-4.8 ... velocity and acceleration between the 1 radian and 1.5 radian'"),
    "4.8": ("phidd", "targets", 2.115, "text, as Fig. 4.7"),
    "4.9": ("torque", "gains", 0.0, "inferred (ch. IV.B text lost): required torque, one figure per load"),
    "4.10": ("torque", "gains", 2.115, "inferred, as Fig. 4.9"),
    "4.11": ("torque", "gains", 4.233, "inferred, as Fig. 4.9"),
    "4.12": ("current", "gains", 0.0, "text: 'the required currents for all loading conditions. Each figure has the "
             "three curves according to three gain values' (numbers inferred)"),
    "4.13": ("current", "gains", 2.115, "as Fig. 4.12"),
    "4.14": ("current", "gains", 4.233, "as Fig. 4.12"),
    "4.15": ("torque+current", "targets", 2.115, "inferred (text lost): torque and current for the 1 and 1.5 rad inputs"),
    "4.16": ("phi_d", "planned", 4.233, "text: 'Figure 4.16 shows the planned input of the desired angle'"),
    "4.17": ("phi", "planned", 4.233, "text: 'Figures 4.17-4.19 show comparisons ... between the step input and "
             "planned input' (quantities inferred)"),
    "4.18": ("torque", "planned", 4.233, "as Fig. 4.17"),
    "4.19": ("current", "planned", 4.233, "as Fig. 4.17"),
    "4.20": ("phi", "damping", 0.0, "text: 'Figures 4.20-4.23 show ... the no damping case with the damping case "
             "(0.5)' (quantities inferred)"),
    "4.21": ("phid", "damping", 0.0, "as Fig. 4.20"),
    "4.22": ("V", "damping", 0.0, "as Fig. 4.20 ('reduction of the vibration of small motion')"),
    "4.23": ("torque", "damping", 0.0, "as Fig. 4.20 ('the required torques ... show less fluctuations')"),
    "4.24": ("phi", "saturation", 4.233, "text: 'Figures 4.24-4.26 show the effect of the saturation for the "
             "4.233 kg loading condition with the position gain of 16' (quantities inferred)"),
    "4.25": ("torque", "saturation", 4.233, "as Fig. 4.24 ('the required torques are also reduced')"),
    "4.26": ("current", "saturation", 4.233, "as Fig. 4.24"),
}
FIG_TARGETS = (1.0, 1.5)
FIG_SATURATION_MA = 15.0


class _FigRuns:
    """Thesis-model runs for the figures, each computed once: the as-run program (RK4 at DELT, truncated
    where it diverges) and, for the 4.233 kg cases where it does, the E002-09 consistent-inverse variant."""

    def __init__(self):
        self._c = {}

    def get(self, load, kv, kp, *, target=1.0, input="step", zeta=0.0, sat=None, consistent=False):
        key = (load, kv, kp, target, input, zeta, sat, consistent)
        if key not in self._c:
            m = erls.ErlsModel(load, zeta=zeta, consistent_inverse=consistent)
            run = erls.simulate_thesis(m, target=target, kv=kv, kp=kp, input=input, saturation_mA=sat,
                                       method="rk4", on_diverge="truncate")
            self._c[key] = run
        return self._c[key]


def _diverged(run) -> bool:
    return run.diverged_at is not None


def _fig_curves(runs: _FigRuns, kind: str, load: float):
    """[(label, run, style)] for one figure kind."""
    out = []
    if kind == "gains":
        for j, (kv, kp) in enumerate(GAINS):
            out.append((f"Kv={kv:g}, Kp={kp:g}", runs.get(load, kv, kp), dict(color=AXIS_COLORS[j])))
            if _diverged(out[-1][1]):
                out.append((f"Kv={kv:g}, Kp={kp:g}, consistent REC (E002-09)",
                            runs.get(load, kv, kp, consistent=True), dict(color=AXIS_COLORS[j], ls="--")))
    elif kind == "targets":
        for j, tgt in enumerate(FIG_TARGETS):
            out.append((f"Φ_d = {tgt:g} rad (Kv=4, Kp=4)", runs.get(load, 4.0, 4.0, target=tgt),
                        dict(color=AXIS_COLORS[j])))
    elif kind == "planned":
        for j, inp in enumerate(("step", "planned")):
            run = runs.get(load, 8.0, 16.0, input=inp)
            out.append((f"{inp} input", run, dict(color=AXIS_COLORS[j])))
            if _diverged(run):
                out.append((f"{inp} input, consistent REC (E002-09)",
                            runs.get(load, 8.0, 16.0, input=inp, consistent=True), dict(color=AXIS_COLORS[j], ls="--")))
    elif kind == "damping":
        for j, z in enumerate((0.0, 0.5)):
            out.append((f"ζ = {z:g} (Kv=2, Kp=1, E002-10)", runs.get(load, 2.0, 1.0, zeta=z), dict(color=AXIS_COLORS[j])))
    elif kind == "saturation":
        for j, sat in enumerate((None, FIG_SATURATION_MA)):
            lab = "ideal (no limit)" if sat is None else f"saturated at {sat:g} mA"
            run = runs.get(load, 8.0, 16.0, sat=sat)
            out.append((lab, run, dict(color=AXIS_COLORS[j])))
            if _diverged(run):
                out.append((f"{lab}, consistent REC (E002-09)", runs.get(load, 8.0, 16.0, sat=sat, consistent=True),
                            dict(color=AXIS_COLORS[j], ls="--")))
    else:
        raise ValueError(kind)
    return out


def _plot_curves(ax, curves, q):
    field, ylabel = _FIG_Q[q]
    stable = [getattr(run, field) for _, run, _ in curves if not _diverged(run)]
    for label, run, style in curves:
        y = getattr(run, field)
        if _diverged(run):
            label = f"{label} — diverges at {run.diverged_at:.3f} s"
            ax.plot(run.t[-1], y[-1], marker="x", color=style.get("color"))
        ax.plot(run.t, y, label=label, **style)
    if stable and any(_diverged(run) for _, run, _ in curves):
        lo = min(float(np.min(y)) for y in stable)
        hi = max(float(np.max(y)) for y in stable)
        pad = 0.1 * (hi - lo + 1e-12)
        ax.set_ylim(lo - pad, hi + pad)
    ax.set(xlabel="t [s]", ylabel=ylabel)


def _table4_ours(runs: _FigRuns) -> dict:
    """Max |Φ̇|, |Φ̈| per load, gain and target (Table 4's quantities; its numbers are lost, E002-12)."""
    out = {}
    for load in LOADS:
        for kv, kp in GAINS:
            for tgt in FIG_TARGETS:
                run = runs.get(load, kv, kp, target=tgt)
                variant = "as run"
                if _diverged(run):
                    run, variant = runs.get(load, kv, kp, target=tgt, consistent=True), "consistent REC (E002-09)"
                out[f"{load:g}kg_kp{kp:g}_{tgt:g}rad"] = {
                    "max_phi_dot": float(np.max(np.abs(run.phi_dot))),
                    "max_phi_ddot": float(np.max(np.abs(run.phi_ddot))), "variant": variant}
    return out


@experiment(SYSTEM, "thesis_figures", title="Figs 4.1-4.26 and Table 4 with the thesis' model",
            reproduces="Figs 4.1-4.26, Table 4", source=S, cost_s=20.0)
def exp_thesis_figures(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("thesis_figures", "Figs 4.1-4.26 (thesis model, one plot per source figure) and Table 4",
                "Figs 4.1-4.26, Table 4")
    runs = _FigRuns()
    r.metrics["table4_ours"] = _table4_ours(runs)
    r.metrics["figure_map"] = {k: {"quantity": v[0], "case": v[1], "load_kg": v[2], "mapping": v[3]}
                               for k, v in THESIS_FIGURES.items()}
    r.metrics["diverged_runs"] = sorted({f"{k[0]:g}kg Kv={k[1]:g} Kp={k[2]:g} target={k[3]:g} {k[4]}"
                                         f"{'' if k[6] is None else f' sat={k[6]:g}mA'}"
                                         f"{' consistent' if k[7] else ''} at {run.diverged_at:.3f} s"
                                         for k, run in runs._c.items() if _diverged(run)})
    r.notes.append("Only Fig. 4.1's caption survives in the OCR; the other numbers are mapped from the ch. IV "
                   "text (metrics figure_map says how). A run that diverges is drawn up to the divergence (×), "
                   "with the consistent-REC variant (E002-09) dashed; with XLMF's Coriolis sign (E002-16) none does.")
    if not ctx.plots:
        return r
    out = Path(ctx.out_dir)
    for num, (q, kind, load, how) in THESIS_FIGURES.items():
        curves = _fig_curves(runs, kind, load)
        qs = q.split("+")
        fig, ax = new_figure(len(qs), 1, figsize=(7, 3.4 * len(qs)), sharex=True)
        for i, qq in enumerate(qs):
            _plot_curves(ax[i, 0], curves, qq)
        ax[0, 0].legend(fontsize=7)
        what = " and ".join(_FIG_NAMES[qq] for qq in qs)
        case = {"gains": "1 rad step, the three gains of Table 3",
                "targets": "1 and 1.5 rad steps, Kv = Kp = 4",
                "planned": "step vs planned input (ramp of slope 2 rad/s from Φ(0), then hold at 1 rad), Kv=8, Kp=16",
                "damping": "no damping vs damping ratio 0.5 (c = 2ζω, ω = 2π·2 Hz), Kv=2, Kp=1",
                "saturation": f"ideal vs current saturated at {FIG_SATURATION_MA:g} mA, Kv=8, Kp=16"}[kind]
        ax[0, 0].set_title(f"Fig. {num}: {what}, {load:g} kg", fontsize=9)
        path = save(fig, out / f"flexible_fig{num.replace('.', '_')}.png")
        r.figure(path, f"Fig. {num} (thesis model, {what}, {load:g} kg; {case}). Mapping: {how}.")
    # overview per load: Φ, Φ̇, Φ̈, T_req, I_req for 1 and 1.5 rad at the three gains
    for load in LOADS:
        fig, ax = new_figure(5, 2, figsize=(10, 12), sharex=True)
        for col, tgt in enumerate(FIG_TARGETS):
            curves = []
            for j, (kv, kp) in enumerate(GAINS):
                curves.append((f"Kv={kv:g}, Kp={kp:g}", runs.get(load, kv, kp, target=tgt), dict(color=AXIS_COLORS[j])))
                if _diverged(curves[-1][1]):
                    curves.append((f"Kv={kv:g}, Kp={kp:g} consistent REC", runs.get(load, kv, kp, target=tgt,
                                                                                  consistent=True),
                                   dict(color=AXIS_COLORS[j], ls="--")))
            for row, q in enumerate(("phi", "phid", "phidd", "torque", "current")):
                _plot_curves(ax[row, col], curves, q)
            ax[0, col].set_title(f"{load:g} kg, Φ_d = {tgt:g} rad", fontsize=9)
        ax[0, 0].legend(fontsize=7)
        path = save(fig, out / f"flexible_thesis_grid_{load:g}kg.png")
        r.figure(path, f"Thesis model, {load:g} kg: total angle, velocity, acceleration, required torque and current "
                       f"for the 1 and 1.5 rad steps at (Kv, Kp) = (2, 1), (4, 4), (8, 16) (cf. Figs 4.1-4.15)")
    return r


# ---------------------------------------------------------------------------------------------
# E002-08 / E002-09: hypotheses for Table 5's loaded rows and Table 6, each tested by running the
# rebuilt program (not by fitting; the three "fit" rows say what a single term would have to be)
# ---------------------------------------------------------------------------------------------
ROUNDING_ATOL = 0.005        # Table 5 prints 5 significant digits: ±0.005 N·m on 148.11 ... 185.76


class _StaticTermModel(erls.ErlsModel):
    """The program's model with one static term changed for loaded runs (hypothesis rows 'fit: ...'):
    ``dFq``/``dFn`` [N·m, N] added times cos θ, the stiffness ``K0`` scaled by ``k_scale``."""

    def __init__(self, load_kg, *, dFq=0.0, dFn=0.0, k_scale=1.0, **kw):
        super().__init__(load_kg, **kw)
        self._dFq, self._dFn = dFq, dFn
        if load_kg > 0:
            self.K0 *= k_scale

    def terms(self, th, thd, V, Vd):
        Mqq, Mqn, Mnq, Mnn, Kn, Fq, Fn = super().terms(th, thd, V, Vd)
        cs = math.cos(th)
        return Mqq, Mqn, Mnq, Mnn, Kn, Fq + self._dFq * cs, Fn + self._dFn * cs


class _TPMatmulM2Model(erls.ErlsModel):
    """XLMF's ``CALL MATMUL(UT,H21,L,M,N,P2)`` (App. B, the TP line) run with M = 2, as XLMMQQ, SMKN
    and SMFN set it (no M line is legible in XLMF, where L = 1 and N = 3 are): MATMUL then reads UT as
    1×2 and H21 as 2×3 column-major, so the arm's deflection-gravity term TP = Uᵀ·H21·W_θᵀ·g uses H21(1,3) =
    ρA∫ψ in the second slot, TP = −g·V·ρA∫ψ·cos θ + g·V·WRDD(2,1)·sin θ instead of +g·V·ρA∫ψ·sin θ.  Storage
    assumed: the word after UT is 0 and the words after H21 are WRDD's first column (MAIN's DIMENSION order);
    at rest WRDD = 0, so T_req(0) depends on neither assumption."""

    def terms(self, th, thd, V, Vd):
        t = list(super().terms(th, thd, V, Vd))
        cs, sn = math.cos(th), math.sin(th)
        h = self.rhoA * self.I_psi
        wrdd21 = -self.c.L * cs * thd * thd
        t[5] += -erls.G * sn * V * h - erls.G * (V * h * cs - V * wrdd21 * sn)
        return tuple(t)


class _XIL32Model(erls.ErlsModel):
    """XIL(3,2) = 0.6 as the OCR of FORM prints it ('0.60000000000000'; XIL(2,3) = 0): the asymmetric
    part drops out of every mass term and adds XLMF's trace FPF = +XIL(3,2)·θ̇² to Fq."""

    def __init__(self, load_kg, xil32=0.6, **kw):
        super().__init__(load_kg, **kw)
        self._x32 = xil32 if load_kg > 0 else 0.0

    def terms(self, th, thd, V, Vd):
        t = list(super().terms(th, thd, V, Vd))
        t[5] += self._x32 * thd * thd
        return tuple(t)


def _set_load_inertia(m: erls.ErlsModel, MX, Ixx, Iyy) -> erls.ErlsModel:
    m.MX, m.Ixx, m.Iyy = MX, Ixx, Iyy
    m.Mqn = m.rhoA * m.I_xipsi + m.load * m.c.L + m.MX
    return m


@functools.lru_cache(maxsize=1)
def _xil_fit() -> dict:
    """M_x and I_xx of a 2.115 kg payload that make T_req(0) = a + b·Kp hit Table 5's row exactly."""
    from scipy.optimize import fsolve
    c = erls.ProgramConstants()
    V0 = erls.table2_initial_deflection(2.115)
    pub = TABLE5[2.115]
    b_pub = (pub[2] - pub[0]) / 15.0
    target = (pub[0] - b_pub, b_pub)
    s = 2.115 / c.ML_ref

    def res(x):
        sp = _set_load_inertia(erls.ErlsModel(2.115), c.MX_ref * s + x[0], c.Ixx_ref * s + x[1], c.Iyy_ref * s
                               ).t0_split(V0)
        return [sp["a"] - target[0], sp["b"] - target[1]]
    x = fsolve(res, [0.0, 0.0])
    return {"MX": c.MX_ref * s + x[0], "Ixx": c.Ixx_ref * s + x[1], "Iyy": c.Iyy_ref * s}


def _xil_fit_model(load_kg: float) -> erls.ErlsModel:
    f = _xil_fit()
    k = load_kg / 2.115
    return _set_load_inertia(erls.ErlsModel(load_kg), f["MX"] * k, f["Ixx"] * k, f["Iyy"] * k)


def table5_hypotheses_2115() -> list[dict]:
    """Hypotheses for the 2.115 kg row's gain-independent +4.589 N·m (E002-08): T_req(0) of both the
    0 kg and the 2.115 kg rows, and the 2.115 kg run's maximum (RK4 at DELT), against Table 5."""
    c = erls.ProgramConstants()
    EI, g, L = c.EI, erls.G, c.L
    V2 = erls.table2_initial_deflection
    base = erls.ErlsModel(2.115).t0_split(V2(2.115))
    need = (TABLE5[2.115][0] - (TABLE5[2.115][2] - TABLE5[2.115][0]) / 15.0) - base["a"]   # −4.589 N·m
    H = [  # (id, description, model(load), V0(load), θ0(load), fitted?)
        ("H0", "as run (reference; XLMF's payload Coriolis sign, E002-16)", lambda ld: erls.ErlsModel(ld), V2,
         lambda ld: 0.0, False),
        ("H0L", "as run but the Lagrangian payload Coriolis sign (the reconstruction before E002-16)",
         lambda ld: erls.ErlsModel(ld, load_coriolis="physical"), V2, lambda ld: 0.0, False),
        ("H1", "payload a point mass (M_x = I_xx = I_yy = 0)", lambda ld: erls.ErlsModel(ld, load_inertia="point"),
         V2, lambda ld: 0.0, False),
        ("H2", "XIL of the printed 2.1151 kg run left in for every load (also 0 kg)",
         lambda ld: _set_load_inertia(erls.ErlsModel(ld), c.MX_ref, c.Ixx_ref, c.Iyy_ref), V2, lambda ld: 0.0, False),
        ("H3", "H41 as the OCR reads it, [M_L, 0, M_x] (no M_x·g at θ = 0)", lambda ld: erls.ErlsModel(ld, h41_ocr=True),
         V2, lambda ld: 0.0, False),
        ("H4", "initial deflection positive (sign of Table 2's 0 kg row)", lambda ld: erls.ErlsModel(ld),
         lambda ld: -V2(ld), lambda ld: 0.0, False),
        ("H5", "initial deflection: uniform-load cantilever ρAgL⁴/8EI + M_L g L³/3EI",
         lambda ld: erls.ErlsModel(ld), lambda ld: -(c.rhoA * g / (8 * EI) + ld * g / (3 * EI)), lambda ld: 0.0, False),
        ("H6", "initial deflection: the model's own static deflection Kn V = Fn", lambda ld: erls.ErlsModel(ld),
         lambda ld: erls.ErlsModel(ld).static_deflection(), lambda ld: 0.0, False),
        ("H7", "Table 2's angle given to θ (POSO(1)), V(0) = 0", lambda ld: erls.ErlsModel(ld), lambda ld: 0.0,
         lambda ld: V2(ld) / L, False),
        ("H8", "ERLS tilted so that the tip starts horizontal (θ₀ = −V₀/L)", lambda ld: erls.ErlsModel(ld), V2,
         lambda ld: -V2(ld) / L, False),
        ("H9", "integrals exact instead of DQG4", lambda ld: erls.ErlsModel(ld, quadrature="exact"), V2,
         lambda ld: 0.0, False),
        ("H10", "rigid-arm moments of the true arm (L³/3, L²/2; not E002-03)",
         lambda ld: erls.ErlsModel(ld, unit_length_arm=False), V2, lambda ld: 0.0, False),
        ("H11", "XLMF's TP through MATMUL with the leftover M = 2 (TP = −g·V·ρA∫ψ·cos θ at rest)",
         lambda ld: _TPMatmulM2Model(ld), V2, lambda ld: 0.0, False),
        ("H11+H3", "H11 and H41 as the OCR reads it", lambda ld: _TPMatmulM2Model(ld, h41_ocr=True), V2,
         lambda ld: 0.0, False),
        ("F1", f"fit: load gravity moment in Fq lowered by {-need:.3f} N·m per 2.115 kg (lever arm "
               f"{(2.115 * L + c.MX_ref) / 2.115 + need / (2.115 * g):.4f} m instead of L + M_x/M_L)",
         lambda ld: _StaticTermModel(ld, dFq=-need * ld / 2.115), V2, lambda ld: 0.0, True),
        ("F2", f"fit: load gravity in Fn raised by {need / base['CTA'] / -2.115:.3f} N per kg",
         lambda ld: _StaticTermModel(ld, dFn=need / base["CTA"] * ld / 2.115), V2, lambda ld: 0.0, True),
        ("F3", f"fit: stiffness Kn scaled by {1 + need / base['minus_CTA_Kn_V0']:.5f} for loaded runs only",
         lambda ld: _StaticTermModel(ld, k_scale=1 + need / base["minus_CTA_Kn_V0"]), V2, lambda ld: 0.0, True),
        ("F4", "fit (two numbers, a and the slope): payload XIL M_x, I_xx (scaled with the load) — "
               + ", ".join(f"{k} = {v:.4g}" for k, v in _xil_fit().items()),
         lambda ld: _xil_fit_model(ld), V2, lambda ld: 0.0, True),
    ]
    rows = []
    for hid, desc, mk, v0, th0, fitted in H:
        row = {"id": hid, "hypothesis": desc, "fitted": fitted}
        for ld in (0.0, 2.115):
            m = mk(ld)
            sp = m.t0_split(v0(ld), th0=th0(ld))
            row[f"T0_{ld:g}kg"] = [sp["a"] + sp["b"] * kp for _, kp in GAINS]
            row[f"dT0_{ld:g}kg"] = [x - p for x, p in zip(row[f"T0_{ld:g}kg"], TABLE5[ld])]
        m = mk(2.115)
        mx = []
        for kv, kp in GAINS:
            run = erls.simulate_thesis(m, kv=kv, kp=kp, method="rk4", V0=v0(2.115), on_diverge="truncate")
            run_th0 = th0(2.115)
            if run_th0:
                run = None    # simulate_thesis starts at θ = 0; the t = 0 algebra above is the test
            mx.append(None if run is None else float(np.max(np.abs(run.torque_req))))
        row["run_max_2.115kg"] = mx
        t0_ok = all(abs(d) <= ROUNDING_ATOL for d in row["dT0_0kg"] + row["dT0_2.115kg"])
        max_ok = all(x is not None and abs(x - p) <= ROUNDING_ATOL for x, p in zip(mx, TABLE5[2.115]))
        row["reproduces_t0"] = t0_ok
        row["reproduces_row"] = t0_ok and max_ok
        rows.append(row)
    return rows


def table5_hypotheses_4233() -> list[dict]:
    """Hypotheses for the 4.233 kg runs (Table 5 row, Table 6; E002-09): each run's maximum required
    torque or the time it diverges."""
    c = erls.ProgramConstants()
    EI, g = c.EI, erls.G
    V2 = erls.table2_initial_deflection(4.233)
    from ..reference.flexible_csmp import simulate_program
    base = erls.ErlsModel(2.115).t0_split(erls.table2_initial_deflection(2.115))
    dT = (TABLE5[2.115][0] - (TABLE5[2.115][2] - TABLE5[2.115][0]) / 15.0) - base["a"]
    sim = erls.simulate_thesis
    H = [  # (id, description, runner(kv, kp, input) -> ThesisRun)
        ("K0", "as run: RK4 at DELT = 6 ms (XLMF's payload Coriolis sign, E002-16)", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K0L", "as run but the Lagrangian payload Coriolis sign (before E002-16)", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233, load_coriolis="physical"), kv=kv, kp=kp, input=i, method="rk4",
            on_diverge="truncate")),
        ("K0E", "Lagrangian sign, RK4 at 1 ms", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233, load_coriolis="physical"), kv=kv, kp=kp, input=i, method="rk4", dt=0.001,
            on_diverge="truncate")),
        ("K1", "as run: AB2 (CSMP ADAMS) at 6 ms", lambda kv, kp, i: sim(erls.ErlsModel(4.233), kv=kv, kp=kp, input=i,
                                                                       method="ab2", on_diverge="truncate")),
        ("K2", "as run: RK4 at 1 ms (the DELT-convergence of K0)", lambda kv, kp, i: sim(erls.ErlsModel(4.233), kv=kv, kp=kp, input=i,
                                                            method="rk4", dt=0.001, on_diverge="truncate")),
        ("K3", "NOSORT order (stale copies), AB2 at 6 ms", lambda kv, kp, i: simulate_program(
            erls.ErlsModel(4.233), kv=kv, kp=kp, input=i, method="ab2", on_diverge="truncate")),
        ("K4", "NOSORT order, AB2 at 1 ms", lambda kv, kp, i: simulate_program(
            erls.ErlsModel(4.233), kv=kv, kp=kp, input=i, method="ab2", dt=0.001, on_diverge="truncate")),
        ("K5", "NOSORT order, RK4 at 6 ms", lambda kv, kp, i: simulate_program(
            erls.ErlsModel(4.233), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K6", "current limited to 15 mA (limiter), RK4 at 6 ms", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233), kv=kv, kp=kp, input=i, method="rk4", saturation_mA=15.0, on_diverge="truncate")),
        ("K7", "REC's valve drop at the present pressure (consistent inverse)", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233, consistent_inverse=True), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K8", "start from the model's own static deflection", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233), kv=kv, kp=kp, input=i, method="rk4",
            V0=erls.ErlsModel(4.233).static_deflection(), on_diverge="truncate")),
        ("K9", "start undeflected, V(0) = 0", lambda kv, kp, i: sim(erls.ErlsModel(4.233), kv=kv, kp=kp, input=i,
                                                                   method="rk4", V0=0.0, on_diverge="truncate")),
        ("K10", "POSO(2) of the printed 2.1151 kg run left in (V(0) = −0.146064 m)", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233), kv=kv, kp=kp, input=i, method="rk4", V0=PROGRAM.v("POSO2"), on_diverge="truncate")),
        ("K11", "initial deflection positive", lambda kv, kp, i: sim(erls.ErlsModel(4.233), kv=kv, kp=kp, input=i,
                                                                     method="rk4", V0=-V2, on_diverge="truncate")),
        ("K12", "initial deflection: uniform-load cantilever formula", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233), kv=kv, kp=kp, input=i, method="rk4",
            V0=-(c.rhoA * g / (8 * EI) + 4.233 * g / (3 * EI)), on_diverge="truncate")),
        ("K13", "XIL of the 2.1151 kg run not scaled to 4.233 kg", lambda kv, kp, i: sim(
            _set_load_inertia(erls.ErlsModel(4.233), c.MX_ref, c.Ixx_ref, c.Iyy_ref), kv=kv, kp=kp, input=i,
            method="rk4", on_diverge="truncate")),
        ("K14", "H41 as the OCR reads it (E002-08 H3)", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233, h41_ocr=True), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K15", "E002-08 fit F1 (load gravity moment), scaled with the load", lambda kv, kp, i: sim(
            _StaticTermModel(4.233, dFq=-dT * 4.233 / 2.115), kv=kv, kp=kp, input=i, method="rk4",
            on_diverge="truncate")),
        ("K16", "E002-08 fit F3 (stiffness scale)", lambda kv, kp, i: sim(
            _StaticTermModel(4.233, k_scale=1 + dT / base["minus_CTA_Kn_V0"]), kv=kv, kp=kp, input=i, method="rk4",
            on_diverge="truncate")),
        ("K17", "E002-08 fit F2 (load gravity in Fn), scaled with the load", lambda kv, kp, i: sim(
            _StaticTermModel(4.233, dFn=dT / base["CTA"] * 4.233 / 2.115), kv=kv, kp=kp, input=i, method="rk4",
            on_diverge="truncate")),
        ("K18", "E002-08 fit F4 (payload XIL), scaled with the load", lambda kv, kp, i: sim(
            _xil_fit_model(4.233), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K21", "XIL(3,2) = 0.6 as the OCR prints it (adds +0.6·θ̇² to Fq)", lambda kv, kp, i: sim(
            _XIL32Model(4.233), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K19", "payload a point mass (M_x = I_xx = I_yy = 0)", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233, load_inertia="point"), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K20", "integrals exact instead of DQG4", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233, quadrature="exact"), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K22", "E002-08 H11+H3: XLMF's TP through MATMUL with M = 2, H41 as the OCR reads it", lambda kv, kp, i: sim(
            _TPMatmulM2Model(4.233, h41_ocr=True), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
        ("K23", "payload two stacked plates of the printed run's 5.125 in × 5/8 in steel plate (XIL from the "
                "plate's geometry, not scaled)", lambda kv, kp, i: sim(
            erls.ErlsModel(4.233, load_inertia="plates"), kv=kv, kp=kp, input=i, method="rk4", on_diverge="truncate")),
    ]
    published = list(TABLE5[4.233]) + [TABLE6["planned"]]
    cases = [(kv, kp, "step") for kv, kp in GAINS] + [(8.0, 16.0, "planned")]
    rows = []
    for hid, desc, runner in H:
        vals = []
        for kv, kp, inp in cases:
            run = runner(kv, kp, inp)
            if run.diverged_at is not None:
                vals.append({"diverged_at": run.diverged_at})
            else:
                vals.append({"max_torque": float(np.max(np.abs(run.torque_req)))})
        ok = all("max_torque" in v and abs(v["max_torque"] - p) <= TOL_PRINTED * p for v, p in zip(vals, published))
        rows.append({"id": hid, "hypothesis": desc, "cases": ["Kp=1", "Kp=4", "Kp=16", "planned Kp=16"],
                     "published": published, "ours": vals, "reproduces": ok})
    return rows


def table5_4233_mx_sensitivity(mx_values=(-0.05, 0.0, 0.05)) -> dict:
    """Max |T_req| of the 4.233 kg runs (Kp = 1, 4, 16, planned) vs the payload's first moment M_x (the
    listing gives XIL only for the 2.1151 kg payload): how well the printed row can identify it."""
    c = erls.ProgramConstants()
    s = 4.233 / c.ML_ref
    out = {}
    for mx in mx_values:
        m = _set_load_inertia(erls.ErlsModel(4.233), mx, c.Ixx_ref * s, c.Iyy_ref * s)
        vals = []
        for kv, kp, inp in [(kv, kp, "step") for kv, kp in GAINS] + [(8.0, 16.0, "planned")]:
            run = erls.simulate_thesis(m, kv=kv, kp=kp, input=inp, method="rk4", on_diverge="truncate")
            vals.append(None if run.diverged_at is not None else float(np.max(np.abs(run.torque_req))))
        out[f"MX={mx:g}"] = vals
    return out


@experiment(SYSTEM, "table5_hypotheses", title="Table 5 loaded rows and Table 6: hypotheses tested by running "
            "the rebuilt program", reproduces="Table 5 (2.115, 4.233 kg), Table 6", source=S, cost_s=25.0)
def exp_table5_hypotheses(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("table5_hypotheses", "Table 5 (loaded rows) and Table 6: what could the thesis' runs have done?",
                "Table 5, Table 6")
    h2 = table5_hypotheses_2115()
    h4 = table5_hypotheses_4233()
    r.metrics["hypotheses_2.115kg"] = h2
    r.metrics["hypotheses_4.233kg"] = h4
    r.metrics["sensitivity_4.233kg_payload_MX"] = table5_4233_mx_sensitivity()
    # the t = 0 algebra: Table 5's 2.115 kg row is exactly a + b·Kp
    pub = TABLE5[2.115]
    b_pub = (pub[2] - pub[0]) / 15.0
    a_pub = pub[0] - b_pub
    sp = erls.ErlsModel(2.115).t0_split(erls.table2_initial_deflection(2.115))
    r.add(_cmp("table5.2.115kg.slope", "Table 5", "∂T_max/∂Kp of the 2.115 kg row = CTB·(Φ_d − Φ₀)", "N·m",
               b_pub, sp["b"], atol=2 * ROUNDING_ATOL / 15.0,
               note=f"published (185.76 − 148.11)/15; the Kp = 4 entry is on the same line to "
                    f"{abs(a_pub + 4 * b_pub - pub[1]):.4f} N·m"))
    r.add(_cmp("table5.2.115kg.offset", "Table 5", "gain-independent part FCO of T_req(0), 2.115 kg", "N·m",
               a_pub, sp["a"], atol=0.006,   # T(Kp=1) − slope: ±0.005 ± 0.0007 from the printed digits
               note="cause not identified: every hypothesis of metrics hypotheses_2.115kg fails (E002-08)"))
    r.notes.append("No listing-supported hypothesis reproduces the 2.115 kg row's offset and keeps the 0 kg row: "
                   "H11+H3 (XLMF's TP through MATMUL with M = 2) fits the 2.115 kg row to the printed digits with no "
                   "fitted number but moves the 0 kg row by -1.85 N·m; the fits F1-F4 reproduce it by construction "
                   "(with XLMF's Coriolis sign the run's maximum is T_req(0)) but none of them reproduces the 4.233 kg "
                   "row or Table 6 (rows K15-K18, K22).")
    return r


@experiment(SYSTEM, "erls_twin", title="MuJoCo twin of the thesis' ERLS model vs the numpy reference",
            reproduces="eqs 2.1-2.2 (cross-validation)", source=S, quick=True, cost_s=2.0)
def exp_erls_twin(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("erls_twin", "ERLS model in MuJoCo (point mass on a slide) vs numpy", "eqs 2.1-2.2")
    for load in LOADS:
        me = erls.ErlsModel(load)
        t, phi = run_erls_twin(load, kv=4.0, kp=4.0, duration=2.0)
        ref = erls.simulate_thesis(me, kv=4.0, kp=4.0, method="rk4", dt=0.001, hydraulics=False, duration=2.0)
        r.crossval[f"phi_{load:g}kg"] = {"max_error": float(np.max(np.abs(phi - ref.phi))), "tolerance": 1e-9,
                                         "unit": "rad"}
    return r


@experiment(SYSTEM, "beam_convergence", title="Physical arm: convergence of the rigid-segment chain vs "
            "Euler-Bernoulli", reproduces="(cross-validation of the MuJoCo model)", source=S, cost_s=2.0)
def exp_beam_convergence(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("beam_convergence", "Rigid-segment chain vs Euler-Bernoulli (hub clamped)", "—")
    study = convergence_study()
    r.metrics["convergence"] = study
    for load in LOADS:
        ref = study["reference"][f"{load:g}"]
        ours = study["hencky"][f"{load:g}"][str(DEFAULT_N)]
        for i in range(3):
            r.add(_cmp(f"eb.freq{i + 1}.{load:g}kg", "Euler-Bernoulli (tip mass & rotary inertia)",
                       f"clamped frequency {i + 1}, {load:g} kg, N={DEFAULT_N}", "Hz", ref["freq_hz"][i],
                       ours["freq_hz"][i], rtol=0.01))
        r.add(_cmp(f"eb.static.{load:g}kg", "Euler-Bernoulli", f"static tip deflection, {load:g} kg", "m",
                   ref["static_m"], ours["static_m"], rtol=0.01))
        r.crossval[f"max_rel_error_{load:g}kg_N{DEFAULT_N}"] = {
            "max_error": max(abs(a / b - 1) for a, b in zip(ours["freq_hz"] + [ours["static_m"]],
                                                            ref["freq_hz"] + [ref["static_m"]])),
            "tolerance": 0.01, "unit": "relative"}
    r.metrics["orders"] = study["orders"]
    if ctx.plots:
        fig, ax = new_figure(1, 1, figsize=(6, 4))
        for layout, ls in (("hencky", "-"), ("naive", "--")):
            for i, key in enumerate(("f1", "f2", "f3", "static")):
                Ns = study["Ns"]
                errs = [study["errors"][layout]["4.233"][key][str(N)] for N in Ns]
                ax[0, 0].loglog(Ns, errs, ls, color=AXIS_COLORS[i], marker="o", ms=3, label=f"{layout} {key}")
        ax[0, 0].set(xlabel="N segments", ylabel="relative error vs Euler-Bernoulli", title="4.233 kg payload")
        ax[0, 0].legend(ncol=2)
        r.figure(save(fig, Path(ctx.out_dir) / "flexible_convergence.png"),
                 "Convergence of the rigid-segment chain: Hencky layout ~1/N², naive ~1/N")
    return r


def convergence_study(Ns=(2, 4, 8, 10, 16, 32), loads=LOADS) -> dict:
    beam = Beam.from_params()
    out = {"Ns": list(Ns), "reference": {}, "hencky": {}, "naive": {}, "errors": {"hencky": {}, "naive": {}},
           "orders": {}}
    for load in loads:
        w = euler_bernoulli_frequencies(load, 3, beam)
        st = euler_bernoulli_static_deflection(load, beam)
        out["reference"][f"{load:g}"] = {"freq_hz": list(w / (2 * math.pi)), "static_m": st}
        for layout in ("hencky", "naive"):
            res, errs = {}, {"f1": {}, "f2": {}, "f3": {}, "static": {}}
            for N in Ns:
                m = physical_model(load, n_segments=N, layout=layout, from_file=False)
                f = clamped_frequencies(m, 3) / (2 * math.pi)
                f = np.concatenate([f, np.full(3 - len(f), np.nan)])
                s = linear_static_deflection(m)
                res[str(N)] = {"freq_hz": [float(x) for x in f], "static_m": s}
                for i in range(3):
                    errs[f"f{i + 1}"][str(N)] = float(abs(f[i] / (w[i] / (2 * math.pi)) - 1))
                errs["static"][str(N)] = float(abs(s / st - 1))
            out[layout][f"{load:g}"] = res
            out["errors"][layout][f"{load:g}"] = errs
            orders = {}
            for key, e in errs.items():
                N1, N2 = 16, 32
                if e.get(str(N1)) and e.get(str(N2)) and e[str(N2)] > 0:
                    orders[key] = math.log(e[str(N1)] / e[str(N2)]) / math.log(N2 / N1)
            out["orders"][f"{layout}_{load:g}"] = orders
    return out


@experiment(SYSTEM, "hydraulic_step", title="Hydraulic actuator: locked-hub pressure step vs closed form",
            reproduces="eqs 2.9-2.11 (cross-validation)", source=S, quick=True, cost_s=1.0)
def exp_hydraulic_step(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("hydraulic_step", "Locked hub, current step 5 mA: P_L(t) vs closed form", "eqs 2.9-2.10")
    err, P_end, P_inf = locked_step_error(5.0, 0.1)
    r.crossval["locked_pressure_time"] = {"max_error": err, "tolerance": 1e-6, "unit": "s"}
    r.metrics.update(P_end=P_end, P_inf=P_inf)
    if ctx.plots:
        hp = hydraulic_params()
        P = np.linspace(0.0, 0.999 * P_inf, 400)
        tc = eb.locked_pressure_time(P, K=hp.K, I=5.0, Ps=hp.Ps, Ctm=hp.Ctm, Vt=hp.Vt, Be=hp.Be)
        fig, ax = new_figure(1, 1, figsize=(6, 3.5))
        ax[0, 0].plot(tc * 1e3, P / 1e6, color=COLORS["reference"], lw=3, label="closed form")
        ts, Ps = locked_step_trace(5.0, 0.1)
        ax[0, 0].plot(ts * 1e3, Ps / 1e6, color=COLORS["motor"], label="MuJoCo + HydraulicServoDrive")
        ax[0, 0].set(xlabel="t [ms]", ylabel="P_L [MPa]", title="locked hub, 5 mA step (eqs 2.9-2.10)")
        ax[0, 0].legend()
        r.figure(save(fig, Path(ctx.out_dir) / "flexible_hydraulic_step.png"),
                 "Load pressure after a 5 mA valve step with the hub locked: drive vs closed form")
    return r


def locked_step_error(current_mA: float, duration: float, timestep: float = TIMESTEP):
    """Max |t_sim − t_closed_form(P_sim)| of the locked-hub pressure response (MuJoCo + drive)."""
    ts, Ps = locked_step_trace(current_mA, duration, timestep)
    hp = hydraulic_params()
    P_inf = eb.locked_pressure_final(K=hp.K, I=current_mA, Ps=hp.Ps, Ctm=hp.Ctm)
    sel = Ps < P_inf - 1e-3 * hp.Ps
    tc = eb.locked_pressure_time(Ps[sel], K=hp.K, I=current_mA, Ps=hp.Ps, Ctm=hp.Ctm, Vt=hp.Vt, Be=hp.Be)
    return float(np.max(np.abs(tc - ts[sel]))), float(Ps[-1]), P_inf


def locked_step_trace(current_mA: float, duration: float, timestep: float = TIMESTEP):
    """(t, P_L) of a valve current step with the hub locked (θ̇ = 0 held exactly)."""
    spec = build_spec(n_segments=2, gravity=False, timestep=timestep)
    spec.joint("hub").range = [-1e-9, 1e-9]
    model = spec.compile()
    hp = hydraulic_params()
    data = mujoco.MjData(model)
    drive = HydraulicServoDrive(model, params=hp, saturate=True)
    drive.reset(data, 0.0)
    n = int(round(duration / timestep))
    ts, Ps = np.zeros(n + 1), np.zeros(n + 1)
    hub = model.jnt_dofadr[model.joint("hub").id]
    hub_q = model.jnt_qposadr[model.joint("hub").id]
    guard = StateGuard(f"{SYSTEM} (locked hub)", model, data)
    for k in range(n):
        data.qvel[hub] = 0.0            # the hub is locked: θ̇ = 0 exactly
        drive.apply(data, current_mA)
        mujoco.mj_step(model, data)
        data.qpos[hub_q] = 0.0
        data.qvel[hub] = 0.0
        guard((k + 1) * timestep, k * timestep)
        ts[k + 1] = data.time
        Ps[k + 1] = drive.PL
    return ts, Ps


@experiment(SYSTEM, "thesis_on_physical", title="The thesis controller on the physical MuJoCo arm",
            reproduces="ch. III controller on the real arm (issue: stability)", source=S, cost_s=6.0)
def exp_thesis_on_physical(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("thesis_on_physical", "Computed torque on Φ = θ + V/L on the physical arm", "ch. III")
    stab, runs = {}, {}
    for load in LOADS:
        m = physical_model(load)
        A, B, Cphi, Cth = linear_plant(m)
        z = transmission_zeros(A, B, Cphi)
        stab[f"{load:g}"] = {"max_real_zero_tau_to_phi": float(np.max(z.real)),
                             "rhp_zeros_re_im": [[float(x.real), float(x.imag)] for x in z if x.real > 1e-6][:4],
                             "erls_zeros_re_im": [[float(x.real), float(x.imag)] for x in erls_zeros(load)],
                             "max_real_zero_tau_to_theta": float(np.max(transmission_zeros(A, B, Cth).real))}
        run = run_physical(load, controller="thesis", kv=8.0, kp=16.0, duration=3.0, saturate=False)
        stab[f"{load:g}"]["simulation_diverged_at_s"] = run.diverged_at
        stab[f"{load:g}"]["max_abs_V_m"] = float(np.nanmax(np.abs(run.V)))
        stab[f"{load:g}"]["final_phi_rad"] = float(run.phi[-1])
        runs[load] = run
        r.add(_cmp(f"physical.thesis.rhp_zero.{load:g}kg", "ch. III on the physical arm",
                   f"largest real part of the zeros of τ→Φ, {load:g} kg", "1/s", [-1e6, 0.0],
                   float(np.max(z.real)), errata="E002-11",
                   note="a right-half-plane zero: computed torque on Φ leaves unstable internal dynamics"))
    r.metrics["stability"] = stab
    if ctx.plots:
        fig, ax = new_figure(2, 1, figsize=(7, 5), sharex=True)
        for i, (load, run) in enumerate(runs.items()):
            ax[0, 0].plot(run.t, run.phi, color=AXIS_COLORS[i], label=f"{load:g} kg")
            ax[1, 0].plot(run.t, run.V, color=AXIS_COLORS[i])
        ax[0, 0].axhline(1.0, color=COLORS["command"], ls="--", lw=0.8)
        ax[0, 0].set(ylabel="Φ [rad]", title="thesis controller (Kv=8, Kp=16) on the MuJoCo arm")
        ax[0, 0].legend()
        ax[1, 0].set(xlabel="t [s]", ylabel="V [m]")
        r.figure(save(fig, Path(ctx.out_dir) / "flexible_thesis_on_physical.png"),
                 "The thesis controller (ch. III, cf. Figs 4.1-4.3) on the physical MuJoCo arm: the tip "
                 "does not settle (unstable internal dynamics, E002-11)")
    r.notes.append("τ→Φ has a real right-half-plane zero on the physical arm (non-minimum phase): computed "
                   "torque on Φ inverts it and leaves an unstable internal dynamics; the ERLS one-mode model's "
                   "zeros are on the imaginary axis (B44 > 0), so the thesis saw no instability.")
    return r


@experiment(SYSTEM, "new_controller", title="Shaped collocated hub servo moves the physical tip 1 rad within "
            "15 mA", reproduces="ch. V recommendation", source=S, cost_s=25.0)
def exp_new_controller(ctx: ExperimentContext) -> ExperimentResult:
    r = _result("new_controller", "ZV-shaped hub servo through the valve, all loads", "ch. V")
    for load in LOADS:
        run = run_physical(load, controller="shaped", target=1.0)
        met = motion_metrics(run.t, run.phi, 1.0, after=run.meta["move_end"])
        # the commanded current (before the valve's 15 mA clamp): the goal is that the clamp never acts
        met.update(peak_current_mA=float(np.max(np.abs(run.current_commanded))),
                   clamped_samples=int(np.count_nonzero(run.current != run.current_commanded)),
                   theta_star=run.meta["theta_star"],
                   f1_hz=run.meta["omega1"] / (2 * math.pi), move_end_s=run.meta["move_end"],
                   diverged_at=run.diverged_at)
        unshaped = run_physical(load, controller="shaped", target=1.0, shaping=False)
        met["residual_unshaped_rad"] = motion_metrics(unshaped.t, unshaped.phi, 1.0,
                                                      after=unshaped.meta["move_end"])["residual_after_move_rad"]
        th = run_physical(load, controller="thesis", kv=8.0, kp=16.0, duration=5.0, saturate=True)
        met["thesis_controller_same_plant"] = {
            "final_phi_rad": float(th.phi[-1]), "peak_current_mA": float(np.max(np.abs(th.current))),
            "peak_commanded_current_mA": float(np.max(np.abs(th.current_commanded))),
            "max_abs_V_m": float(np.max(np.abs(th.V))), "diverged_at": th.diverged_at,
            **motion_metrics(th.t, th.phi, 1.0, after=1.0)}
        r.metrics[f"{load:g}kg"] = met
        r.add(_cmp(f"new.peak_current.{load:g}kg", "goal (issue 5)",
                   f"peak commanded valve current (before the 15 mA clamp), {load:g} kg", "mA", [0.0, 15.0],
                   met["peak_current_mA"]))
        r.add(_cmp(f"new.residual.{load:g}kg", "goal (issue 5)", f"residual tip error after the move, {load:g} kg",
                   "rad", [0.0, 0.02], met["residual_after_move_rad"]))
        if ctx.plots:
            fig, ax = new_figure(2, 1, figsize=(7, 5), sharex=True)
            ax[0, 0].plot(run.t, run.phi, color=COLORS["motor"], label="tip Φ (shaped)")
            ax[0, 0].plot(unshaped.t, unshaped.phi, color=COLORS["reference"], label="tip Φ (unshaped)")
            ax[0, 0].plot(run.t, run.theta, color=COLORS["model"], label="hub θ")
            ax[0, 0].set(ylabel="angle [rad]", title=f"physical arm, {load:g} kg")
            ax[0, 0].legend()
            ax[1, 0].plot(run.t, run.current, color=COLORS["command"])
            ax[1, 0].set(xlabel="t [s]", ylabel="valve current [mA]")
            r.figure(save(fig, Path(ctx.out_dir) / f"flexible_new_controller_{load:g}kg.png"),
                     f"New controller on the MuJoCo arm, {load:g} kg payload")
    return r


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
#: the unit of every metric ``mjarm run flexible`` reports (thesis model, physical arm)
METRIC_UNITS = {"max_required_torque": "N·m", "max_current": "mA", "max_phi_dot": "rad/s", "max_phi_ddot": "rad/s²",
                "final_phi": "rad", "settling_time_2pct": "s", "max_commanded_current": "mA", "max_torque": "N·m",
                "settling_time_s": "s", "residual_after_move_rad": "rad", "overshoot_rad": "rad", "wall_time_s": "s"}


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--load", default=0.0, help="tip payload [kg] (thesis: 0, 2.115, 4.233)")
    p.add_argument("--target", default=1.0, help="desired tip (total) angle [rad]")
    p.add_argument("--gains", type=str, default=None, help="KV,KP of the thesis controller (default 8,16)")
    p.add_argument("--input", choices=("step", "planned"), default=None,
                   help="the thesis controller's command (default step)")
    p.add_argument("--damping", default=0.0, help="small-motion damping ratio ζ (thesis model)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a Table 1 or App. B program constant (units as printed; see mjarm params flexible), "
                        "e.g. --set PS=2.0e7; the thesis model takes all of them, the physical arm its beam, rotor "
                        "and hydraulics; repeatable, each NAME once")
    p.add_argument("--model", choices=("thesis", "physical"), default="thesis")
    p.add_argument("--controller", choices=("thesis", "shaped"), default="thesis")
    p.add_argument("--saturate", action="store_true",
                   help="limit the valve current to 15 mA (always on with --controller shaped, designed for it)")
    p.add_argument("--duration", default=None)
    p.add_argument("--exaggerate", default=None, help="bending exaggeration of the video only (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plots", default=None, metavar="DIR", help="write the time-history plot here")
    p.add_argument("--video", default=None, metavar="FILE", help="render a physical run to an mp4 (OSMesa)")


def _parse_gains(s: str):
    try:
        kv, kp = (parse_number(x) for x in str(s).split(","))
    except ValueError:
        raise ParameterError("--gains", s, "KV,KP (two numbers)") from None
    kv = check_finite_number("--gains KV", kv, lo=0.0, hi=1e3, lo_open=True)
    kp = check_finite_number("--gains KP", kp, lo=0.0, hi=1e4, lo_open=True)
    return kv, kp


def run(args: argparse.Namespace) -> dict:
    load = check_finite_number("--load", getattr(args, "load", 0.0), lo=0.0, hi=LOAD_MAX_KG)
    target = check_finite_number("--target", getattr(args, "target", 1.0), lo=-3.0, hi=3.0)
    gains = getattr(args, "gains", None)
    kv, kp = _parse_gains("8,16" if gains is None else gains)
    zeta = check_finite_number("--damping", getattr(args, "damping", 0.0), lo=0.0, hi=5.0)
    inp_given = getattr(args, "input", None)
    inp = "step" if inp_given is None else inp_given
    if inp not in ("step", "planned"):
        raise ParameterError("--input", inp, "'step' or 'planned'")
    model = getattr(args, "model", "thesis")
    controller = getattr(args, "controller", "thesis")
    if model not in ("thesis", "physical"):
        raise ParameterError("--model", model, "'thesis' or 'physical'")
    if controller not in ("thesis", "shaped"):
        raise ParameterError("--controller", controller, "'thesis' or 'shaped'")
    if controller == "shaped" and gains is not None:
        raise ParameterError("--gains", gains, "unset with --controller shaped (its gains come from the linearized arm)")
    if controller == "shaped" and inp_given is not None:
        raise ParameterError("--input", inp_given, "unset with --controller shaped (it plans its own shaped move)")
    sat = 15.0 if getattr(args, "saturate", False) or controller == "shaped" else None
    video = getattr(args, "video", None)
    exag_given = getattr(args, "exaggerate", None)
    if video is not None and model != "physical":
        raise ParameterError("--video", video, "only with --model physical (the thesis model has no geometry to render)")
    if exag_given is not None and video is None:
        raise ParameterError("--exaggerate", exag_given, "only with --video FILE (it scales the rendered bending)")
    exag = check_finite_number("--exaggerate", 1.0 if exag_given is None else exag_given, lo=0.0, hi=EXAGGERATE_MAX)
    sets = parse_assignments(getattr(args, "set", None))
    t1, prog = assign_to_sets(sets, TABLE1, PROGRAM)
    refuse_override(prog, PROGRAM, "FINTIM", "the listing's run length, which a run takes from --duration")
    duration = getattr(args, "duration", None)
    if duration is not None:              # at least one step: the program's DELT, or the physical arm's
        duration = check_finite_number("--duration", duration, hi=DURATION_MAX_S,
                                       lo=prog.si("DELT") if model == "thesis" else TIMESTEP)
    params = {"load_kg": load, "target_rad": target, "kv": kv, "kp": kp, "input": inp, "damping": zeta,
              "model": model, "controller": controller, "saturation_mA": sat,
              "set": sets}
    if controller == "shaped":          # the thesis controller's gains and command do not apply
        params.update(kv=None, kp=None, input=None)
    units = {"angle": "rad", "torque": "N·m", "current": "mA", "time": "s", "deflection": "m", **METRIC_UNITS}
    t0 = time.perf_counter()
    if model == "thesis":
        if controller != "thesis":
            raise ParameterError("--controller", controller, "'thesis' with --model thesis")
        m = erls.ErlsModel(load, program_constants(prog, t1), zeta=zeta)
        rr = erls.simulate_thesis(m, target=target, kv=kv, kp=kp, input=inp, saturation_mA=sat,
                                  duration=duration or 5.0, method="rk4", on_diverge="truncate")
        if rr.diverged_at is not None:                  # the CLI's convention for a run that blows up: exit 3
            raise NonFiniteStateError(SYSTEM, rr.diverged_at, "the thesis model's state (θ, V, θ̇, V̇, P_L)")
        metrics = {"max_required_torque": float(np.max(np.abs(rr.torque_req))),
                   "max_current": float(np.max(np.abs(rr.current))),
                   "max_phi_dot": float(np.max(np.abs(rr.phi_dot))),
                   "max_phi_ddot": float(np.max(np.abs(rr.phi_ddot))),
                   "final_phi": float(rr.phi[-1]),
                   "settling_time_2pct": erls.settling_time(rr.t, rr.phi, target,
                                                            relative_to=abs(target - rr.phi[0]))}
        tr = (rr.t, rr.phi, rr.torque_req, rr.current)
    else:
        if zeta:
            raise ParameterError("--damping", zeta, "0 with --model physical (structural damping is built in)")
        thesis_kw = {"kv": kv, "kp": kp, "input": inp} if controller == "thesis" else {}
        pr = run_physical(load, controller=controller, target=target, duration=duration,
                          saturate=sat is not None, t1=t1, p=prog, **thesis_kw)
        if pr.diverged_at is not None:
            raise NonFiniteStateError(SYSTEM, pr.diverged_at, "the physical arm's qpos / qvel")
        metrics = {"max_current": float(np.max(np.abs(pr.current))),
                   "max_commanded_current": float(np.max(np.abs(pr.current_commanded))),
                   "max_torque": float(np.max(np.abs(pr.torque))), "final_phi": float(pr.phi[-1])}
        metrics.update(motion_metrics(pr.t, pr.phi, target, after=pr.meta.get("move_end", pr.t[-1])))
        tr = (pr.t, pr.phi, pr.torque, pr.current)
        if video:
            metrics["video"] = render_run(load, pr, video, exaggerate=exag)
    metrics["wall_time_s"] = time.perf_counter() - t0
    out = {"system": SYSTEM, "params": params, "metrics": metrics, "units": units}
    if model == "physical" and controller == "thesis":   # a reader of 3 A and 2.8 rad of overshoot needs the why
        out["note"] = ("computed torque on Φ = θ + V/L leaves the physical arm's zero dynamics unstable (τ → Φ "
                       "has a right-half-plane zero; errata E002-11): this run shows that, it is not a move; "
                       "--controller shaped is the controller for the physical arm")
    if getattr(args, "plots", None):
        fig, ax = new_figure(3, 1, figsize=(7, 6), sharex=True,
                             title=f"Flexible link, {model} model, {controller} controller, load {load:g} kg")
        for a, y, lab in zip(ax[:, 0], tr[1:], ("Φ [rad]", "torque [N·m]", "current [mA]")):
            a.plot(tr[0], y)
            a.set(ylabel=lab)
        ax[2, 0].set(xlabel="t [s]")
        metrics["plot"] = str(save(fig, Path(args.plots) / f"flexible_{model}_{controller}_{load:g}kg.png"))
    return out


def render_run(load, pr: PhysicalRun, path, *, exaggerate: float = 1.0) -> dict:
    """Video of a physical run; flex joint angles multiplied by ``exaggerate`` (visual only)."""
    from ..render import render_states
    from ..models import compile_spec, load_spec
    exaggerate = check_finite_number("exaggerate", exaggerate, lo=0.0, hi=EXAGGERATE_MAX)   # < 0 mirrors
    spec = set_payload(load_spec("flexible_link"), load)
    model = compile_spec(spec)
    q = pr.qpos.copy()
    q[:, 1:] *= exaggerate
    return render_states(model, pr.t, q, path, camera="side", label=f"{load:g} kg, bending x{exaggerate:g}")


def summarize(out: dict) -> str:
    m, p = out["metrics"], out["params"]
    lines = [f"flexible link ({p['model']} model, {p['controller']} controller), load {p['load_kg']:g} kg, "
             f"target {p['target_rad']:g} rad"]
    for k, v in m.items():
        unit = METRIC_UNITS.get(k, "")
        lines.append(f"  {k}: {v:.6g}{' ' + unit if unit else ''}" if isinstance(v, float) else f"  {k}: {v}")
    if out.get("note"):
        lines.append(f"  note: {out['note']}")
    return "\n".join(lines)


def bench_cases():
    """``mjarm bench``: the physical arm under the shaped hub servo (hydraulic callback) and the ERLS twin
    under the thesis controller vs the numpy ERLS program (the ``erls_twin`` cross-validation)."""
    load = 2.115
    me = erls.ErlsModel(load)
    return [
        BenchCase(system=SYSTEM, name="physical arm, shaped servo", duration_s=0.5,
                  model=lambda: physical_model(load, timestep=TIMESTEP, beam=Beam.from_params(TABLE1, PROGRAM)),
                  run_what=f"{DEFAULT_N}-segment beam, {load} kg, servovalve + pressure callback, shaped hub servo, "
                           f"Euler at {TIMESTEP * 1e3:g} ms (run_physical)",
                  run=lambda T: run_physical(load, duration=T),
                  reference_what="none in time (the beam's reference is the Euler-Bernoulli frequency equation "
                                 "and statics)"),
        BenchCase(system=SYSTEM, name="ERLS twin, thesis controller", duration_s=1.0,
                  model=lambda: erls_twin_spec(me, timestep=0.001).compile(),
                  run_what=f"the program's 2-DOF model as bodies, {load} kg, Kv = Kp = 4, ideal torque, RK4 at 1 ms "
                           "(run_erls_twin)",
                  run=lambda T: run_erls_twin(load, kv=4.0, kp=4.0, duration=T),
                  reference_what="the ERLS program in numpy, RK4 at 1 ms (reference.flexible_erls.simulate_thesis)",
                  reference=lambda T: erls.simulate_thesis(me, kv=4.0, kp=4.0, method="rk4", dt=0.001,
                                                           hydraulics=False, duration=T))]


register_system(System(name=SYSTEM, title="Single flexible link on an electrohydraulic actuator (ERLS)",
                       source=SOURCE, add_run_arguments=add_run_arguments, run=run, summarize=summarize,
                       bench=bench_cases))
