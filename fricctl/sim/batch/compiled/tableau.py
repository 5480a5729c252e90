r"""Dormand–Prince 5(4) Butcher tableau, as scipy's ``RK45`` carries it (Dormand & Prince 1980).

Stages :math:`k_s = f(x + h \sum_{j<s} A_{sj} k_j)`, s = 0..5 (:math:`c_s = \sum_j A_{sj}`),
fifth-order solution :math:`x_{n+1} = x + h \sum_s B_s k_s` (local extrapolation), seventh stage
:math:`k_6 = f(x_{n+1})` (first same as last), error estimate
:math:`e = h \sum_{s=0}^{6} E_s k_s` (difference of the embedded fourth-order solution), and the
continuous extension (4th order, Shampine 1986)

.. math:: x(t + \vartheta h) = x + h \sum_{s=0}^{6} k_s \sum_{q=1}^{4} P_{sq}\, \vartheta^q .

Plain numpy arrays; :mod:`fricctl.sim.batch.compiled.dopri` freezes them into the compiled code.
"""

from __future__ import annotations

import numpy as np

#: Order of the propagated solution; the error estimate is of the embedded order 4.
ORDER = 5
ERROR_ORDER = 4

C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])

#: Number of stages including the FSAL stage k_6 = f(x_{n+1}).
N_STAGES = 7
