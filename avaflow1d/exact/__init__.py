"""Exact solutions: the travelling shock, the parabolic similarity cap and the dam breaks."""

from .cap import SimilarityCap
from .dambreak import RitterDamBreak, stoker_state

__all__ = ["SimilarityCap", "TravellingShock", "RitterDamBreak", "stoker_state", "exact_solution"]


def __getattr__(name):
    # The shock loads on first use: every run imports this package (a release's
    # cap profile lives in .cap), few need the shock.
    if name == "TravellingShock":
        from .shock import TravellingShock

        return TravellingShock
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def exact_solution(scene):
    """The exact solution of a scene, or None if it has none.

    A cap released on a plane with phi = delta (or isotropic K) and no basal
    topography gives a `SimilarityCap`; a Riemann release satisfying the jump
    condition (11) on a track with zero net source gives a `TravellingShock`.
    """
    import math

    from ..physics import Physics

    physics = Physics(scene)
    rel, topo = scene.release, scene.topography
    if topo.kind != "plane" or topo.basal is not None or physics.switching:
        return None
    zeta = topo.inclination
    beta = scene.eps * scene.gravity * math.cos(zeta) * physics.k_act
    accel = scene.gravity * (math.sin(zeta) - math.tan(scene.material.basal_friction) * math.cos(zeta))
    if rel.kind == "cap":
        return SimilarityCap.from_release(accel, beta, rel.centre, rel.half_length, rel.height,
                                          rel.velocity, rel.spread_rate)
    if rel.kind == "riemann":
        from .shock import TravellingShock

        if abs(accel) > 1e-12 * scene.gravity or rel.left_h <= 0 or rel.right_h <= 0:
            return None
        shock = TravellingShock(beta, rel.left_h, rel.left_u, rel.right_h, rel.right_u, rel.position)
        scale = beta * max(rel.left_h, rel.right_h)
        if rel.right_h > rel.left_h and abs(shock.jump_residual()) <= 1e-6 * scale:
            return shock
    return None
