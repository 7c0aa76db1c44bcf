"""Controllers, each callable once per physics step (see :class:`mjarm.sim.Controller`)."""
from .curve_following import CurveFollower, JointEncoders

__all__ = ["CurveFollower", "JointEncoders"]
