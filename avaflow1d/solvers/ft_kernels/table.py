"""The records of the noc-ft step: the margin table's fields, the tracking options, the
status codes, and the `Margin` and `Update` records of one margin in a substep."""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .. import kernels as K

__all__ = ["MF_SIGMA", "MF_X", "MF_U", "MF_KIND", "MF_T0", "MF_XI0", "MF_HE", "MF_VE",
           "MF_ACC", "MF_BETA", "MF_SIZE", "KIND_EDGE", "KIND_FAN", "FTI_NEAR",
           "FTI_MOMENTUM", "FTI_VCELLS", "FTI_SOURCE", "FTI_FACE", "FTI_BAND", "FTI_THIRD",
           "FTI_SIZE",
           "NEAR", "FTF_EMPTY", "FTF_RIEMANN", "FTF_XMIN", "FTF_WENO2_EPS", "FTF_SIZE",
           "OK", "REJECT", "SHORT", "ESCAPE", "Margin", "Update"]

# Margin table fields.
MF_SIGMA, MF_X, MF_U, MF_KIND, MF_T0, MF_XI0, MF_HE, MF_VE, MF_ACC, MF_BETA = range(10)
MF_SIZE = 10
#: Margin kinds: where h vanishes smoothly (the cap), or born at finite depth (a dam).
KIND_EDGE, KIND_FAN = 0, 1

# Integer tracking options.
FTI_NEAR, FTI_MOMENTUM, FTI_VCELLS, FTI_SOURCE, FTI_FACE, FTI_BAND, FTI_THIRD = range(7)
FTI_SIZE = 7
#: FTI_THIRD = 1 (solver.order = 3): at an edge margin the crossed face and the margin
#: region are integrated in time at third order and the margin cell's momentum is split
#: with its fitted velocity (`update._face_integrals`, `update._update`).
NEAR = {"quadratic": 0, "anchored": 1, "linear": 2, "weno2": 3, "interior": 4}
# Float tracking options.
FTF_EMPTY, FTF_RIEMANN, FTF_XMIN, FTF_WENO2_EPS = range(4)
FTF_SIZE = 4

OK, REJECT, SHORT, ESCAPE = 0, 1, 2, 3

#: Reconstructions that the MC band near a margin replaces (limited linear slopes).
_BANDED = (K.RECON["minmod"], K.RECON["vanleer"], K.RECON["superbee"], K.RECON["weno2"])
_WENO3 = K.RECON["weno3"]
#: The K modes of `_update` as an array, so that calls pass int64 values, not literals.
_KMODE = np.arange(3, dtype=np.int64)
_FLAGS = np.array([False, True])

Margin = namedtuple("Margin", ("sigma", "P", "xi", "xi_c", "d", "u", "u_s", "a", "b", "inner",
                               "kind"))
"""One margin at the start of a substep, in its outward frame: padded index P of
the margin cell, margin xi and cell centre xi_c, distance d from the cell's inner
face, outward velocity u and du/ds (s the distance into the material), the profile
q(s) = a s + b s^2 fitted to the inner cells, the number of inner cells (0-2) that
fit had, and the kind (`KIND_EDGE`, `KIND_FAN`)."""

Update = namedtuple("Update", ("x", "u", "case", "inner_new", "outer_new", "margin_new",
                               "h_in", "m_in", "h_out", "m_out", "part_in", "part_out",
                               "trial_in", "trial_out", "limit_in", "limit_out"))
"""The tracking update of one margin: new position x and (lab) velocity u, the case
(1-4), the new indices of the inner and outer new cells and which of them is the new
margin cell, their contents (lab momentum) and the inner new cell's parts from the
inner cell and from the margin cell; the outward momenta before the friction
threshold and its limits (for the rest test)."""

#: Values per margin in the flat arrays of fitted margins (`_fit_all`, `_mg`).
_MGF = 11
