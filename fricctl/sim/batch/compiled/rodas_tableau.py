r"""Rodas4 coefficients (Hairer & Wanner, *Solving ODEs II*, §IV.7, Table 7.2; their code RODAS, METHOD = 1).

A Rosenbrock method of order 4 with an embedded order-3 solution, six stages, L-stable and stiffly
accurate: for :math:`\dot x = f(x)` (autonomous: the smooth closed loops are) and
:math:`W = I/(h\gamma) - J`, :math:`J = \partial f / \partial x` at the step's start,

.. math::

    W k_i = f\Big(x + \sum_{j<i} a_{ij} k_j\Big) + \frac1h \sum_{j<i} c_{ij} k_j, \qquad i = 1..6,

in the transformed stage variables of Hairer–Wanner (IV.7.25); the solution is
:math:`x_{n+1} = x + \sum_{j\le 5} a_{6j} k_j + k_6` with the stiffly accurate structure
:math:`a_{6j} = a_{5j} + \delta_{j5}` (stage 6 starts at the embedded solution
:math:`\hat x = x + \sum_{j\le 4} a_{5j} k_j + k_5`), so the error estimate is :math:`k_6` itself. The
continuous extension (order 3) is

.. math::

    x(t + \vartheta h) = (1-\vartheta)\,x_n + \vartheta\,\big(x_{n+1} + (1-\vartheta)(d_1 + \vartheta d_2)\big),
    \quad d_1 = \sum_{j\le5} H_{1j} k_j, \quad d_2 = \sum_{j\le5} H_{2j} k_j .

Plain numpy arrays (the 16 digits of the published table); :mod:`fricctl.sim.batch.compiled.rodas` freezes
them into the compiled code. ``tests/test_rodas.py`` checks the order conditions and the stability
function numerically.
"""

from __future__ import annotations

import numpy as np

#: Order of the propagated solution; the error estimate k_6 is that of the embedded order 3.
ORDER = 4
ERROR_ORDER = 3
N_STAGES = 6
GAMMA = 0.25

#: a_ij (stage arguments, rows 2..5; row 6 is row 5 plus k_5, see the module docstring)
A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [0.9466785280815826, 0.2557011698983284, 0.0, 0.0, 0.0],
    [3.314825187068521, 2.896124015972201, 0.9986419139977817, 0.0, 0.0],
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 0.0],
])
#: c_ij (the stage couplings divided by h), rows 2..6
C = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0],
    [-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0],
    [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160, 0.0],
    [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054],
])
#: dense output H (2 × 5)
H = np.array([
    [10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823, 1.025137723295662],
    [-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386, -6.594389125716872],
])
