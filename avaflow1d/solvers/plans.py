"""Compile plans of the backends: which kernels a first run compiles in its own process and
which a second process compiles at the same time (`avaflow1d.compiling.prebuild`).

The argument codes are the types the compiled step passes to each kernel
(`avaflow1d.compiling.Plan`); tests/test_startup.py compares them with a run's
compiles, so a kernel whose arguments change fails there, not silently slow.
The pieces are split so that both processes take about as long: the corrector
(and noc-ft's margin update) in the worker, the rest here.
"""

from __future__ import annotations

from ..compiling import Plan

__all__ = ["NOC", "NOC_FT", "NOC3", "NOC_FT3"]

_K = "avaflow1d.solvers.kernels."
_F = "avaflow1d.solvers.ft_kernels."
_K3 = "avaflow1d.solvers.kernels3."

#: Order-2 pieces the third-order step calls too.
_BOUNDARIES = (
    (_K + "boundaries", "pad", "f1 f1 i i1 f1"),
    (_K + "boundaries", "no_entry", "f1 f1 f1 f f i1 f1"),
    (_K + "corrector", "cutoff", "f1 f1 i i f"),
)
_NOC_HERE = _BOUNDARIES + (
    (_K + "reconstruction", "reconstruct_pair", "f1 f1 i f f1 f1 f1 f1"),
    (_K + "reconstruction", "reconstruct", "f1 i f f1 f1"),
    (_K + "corrector", "new_contents", "f1 f1 f1 f1 i i"),
    (_K + "predictor", "predict", "f1 f1 f1 f1 f1 f1 b f1 b i f3 i1 f1 f"),
)
_CORRECT = (_K + "corrector", "correct", "f1 f1 f1 f1 f1 b f1 f1 f1 f1 f1 i f3 i1 f1 f")
_FINISH = (_F + "finish", "_finish",
           "f1 i f2 f1 f1 f1 f1 f1 f1 f1 f1 f1 f1 f1 f1 f1 b i f f f3 f f i1 f1 f1 b b b f f f f b1 b b")
#: The margin pieces of noc-ft at either order; margin_fits early: the worker's
#: _finish calls _fits and finds it in the cache.
_MARGINS_HERE = (
    (_F + "step", "_frame", "f1 f1 i f2 i i1 f1 i1 f1"),
    (_F + "fits", "margin_fits", "f1 f1 i f2 i i1 f1 f1"),
    (_F + "finish", "_overwrite_fan", "f1 f1 i f2 f i f f"),
    (_F + "finish", "_margin_contents", "f1 f1 f1 f1 f1 f1 f1 i i i i1"),
    (_F + "finish", "_held_nodes", "f1 i f1 f1 f1 i"),
    (_F + "finish", "_held_inner", "f1 b1"),
)

#: `noc` at order 2.
NOC = Plan(
    probe=(_K + "stepping", "max_speed", "f1 f1 f3 b f"),
    here=_NOC_HERE,
    worker=(_CORRECT,),
)

#: `noc-ft` at order 2 (the noc pieces load from the cache after a noc run).
NOC_FT = Plan(
    probe=(_F + "step", "_midstep_speed", "f1 f1 f2 i f3 i1 f1"),
    here=_NOC_HERE + _MARGINS_HERE + (
        (_F + "slopes", "_margin_slopes", "f1 f1 f1 f1 f1 f1 b f1 i1 i i i1 f f b1"),
        (_F + "finish", "_node_fluxes", "f1 i f1 f1 f1 f"),
    ),
    worker=(_FINISH, _CORRECT),
)

_NOC3_HERE = _BOUNDARIES + (
    (_K3 + "reconstruction", "reconstruct", "f1 f1 i f1 b i1 f1"),
    (_K3 + "predictor", "predict", "f3 i f3 i1 f1 f"),
    (_K + "stepping", "max_speed", "f1 f1 f3 b f"),
)
_CORRECT3 = (_K3 + "corrector", "correct", "f3 f1 f3 f1 f1 i f3 i1 f1 f")

#: `noc` at order 3 (the probe is a third-order kernel: an order-2 cache says nothing).
NOC3 = Plan(
    probe=(_K3 + "corrector", "new_contents", "f3 i i"),
    here=_NOC3_HERE,
    worker=(_CORRECT3,),
)

#: `noc-ft` at order 3.
NOC_FT3 = Plan(
    probe=(_F + "order3", "_simpson_node_fluxes", "f1 i f3 f1 f"),
    here=_NOC3_HERE + ((_K3 + "corrector", "new_contents", "f3 i i"),) + _MARGINS_HERE + (
        (_F + "order3", "_margin_quadratics", "f3 f1 f1 f1 i1 i f f1 b b f"),
        (_F + "step", "_midstep_speed", "f1 f1 f2 i f3 i1 f1"),
    ),
    worker=(_FINISH, _CORRECT3),
)
