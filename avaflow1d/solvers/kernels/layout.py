"""How the NT kernels' arguments are laid out: option indices, coefficient sets and fields, codes.

Options travel as a small integer array (`IOPT_*` indices) and a float array
(`FOPT_*`), the x-dependent coefficients as one array ``coef[set, field, cell]``
(sets `CENTRE`, `RIGHT`, `LEFT` quarter points; fields `BETA_ACT` ...), so every
call of a kernel has one type signature and compiles once.
"""

#: Reconstruction codes.
RECON = {"central": 0, "minmod": 1, "mc": 2, "vanleer": 3, "superbee": 4, "weno2": 5, "weno3": 6,
         "central3": 7}
#: Boundary kinds.
SIDE = {"free": 0, "outflow": 1, "inflow": 2, "wall": 3}

# Integer options.
IOPT_RECON, IOPT_JACOBIAN_FREE, IOPT_SWITCHING, IOPT_REST_ACTIVE = 0, 1, 2, 3
IOPT_RESIST, IOPT_U2, IOPT_LEFT, IOPT_RIGHT, IOPT_CUTOFF = 4, 5, 6, 7, 8
IOPT_WET_DRY = 9
IOPT_SIZE = 10
# Float options.
FOPT_DX, FOPT_H_DRY, FOPT_H_MIN, FOPT_IN_LH, FOPT_IN_LM, FOPT_IN_RH, FOPT_IN_RM = range(7)
FOPT_WENO_EPS, FOPT_ROUNDING, FOPT_CFL_LIMIT = 7, 8, 9
FOPT_SIZE = 10
# Coefficient sets and fields.
CENTRE, RIGHT, LEFT = 0, 1, 2
BETA_ACT, BETA_PASS, DBETA_ACT, DBETA_PASS, DRIVE, RESIST, RESIST_U2 = range(7)
FIELDS = 7

# The boundary kinds of `SIDE` as the kernels test them.
_FREE, _OUTFLOW, _INFLOW, _WALL = 0, 1, 2, 3
