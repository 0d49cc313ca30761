"""Float form of :func:`vtol_tracking.core.controller.law_reference` (the control hot path).

Same equations, same order, on Python floats: numpy costs ~1 us per call on 3-vectors, which
would make one step several hundred us. Two deliberate rewrites, both exact identities:
R(Q~) is formed from Q~ directly instead of R(Q) R(Q_d)^T, and S(a)^T b is written -(a x b).
``test/core/test_controller.py::test_fast_form_equals_reference_form`` pins the forms together.

:func:`law` runs the compiled form of :func:`law_python` (``_claw.c``, the same expressions on C
doubles: the same results bit for bit, ``test/core/test_claw.py``) when it was built, as CPython
runs ``_heapq`` for ``heapq``; the environment variable ``VTOL_TRACKING_PURE_PYTHON=1`` (read at
import) turns it off. :data:`COMPILED` says which form runs.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .law_types import ControlOutput, Diagnostics, ExtractionError
from .rotation import kinematics_scalar, rotation_scalar

try:
    from . import _claw as _claw_built
except ImportError:  # not built (no C compiler at install): the Python form
    _claw_built = None
_claw = _claw_built
if os.environ.get('VTOL_TRACKING_PURE_PYTHON', '') not in ('', '0'):
    _claw = None
#: True when :func:`law` runs the compiled form
COMPILED = _claw is not None
#: True when the compiled form was built (whether or not it runs)
BUILT = _claw_built is not None


def set_compiled(enabled: bool) -> bool:
    """Run the compiled form (``True``; only if :data:`BUILT`) or the Python form (``False``)
    from now on, in this process; returns the previous setting. For benchmarks and tests."""
    global _claw, COMPILED
    before = COMPILED
    _claw = _claw_built if enabled else None
    COMPILED = _claw is not None
    return before


_tanh = math.tanh
_sqrt = math.sqrt


def _fl(v):
    """A 3-vector as Python floats (numpy scalars are slow in float arithmetic)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    a, b, c = v  # unpacked and converted inline: half the cost of a comprehension
    return float(a), float(b), float(c)


_consts_key = (None, None)
_consts = ()


def constants(gains, vehicle) -> tuple:
    """The law's 15 constants in ``_claw.law``'s order (cached for the last gains and vehicle:
    both are frozen, so a change of gains is a new object)."""
    global _consts_key, _consts
    if _consts_key[0] is not gains or _consts_key[1] is not vehicle:
        G, V = gains, vehicle
        J1, J2, J3 = V.inertia
        _consts = tuple(
            float(c)
            for c in (
                G.k_p, G.k_d, G.lam, G.k_theta1, G.k_theta2, G.k_beta, G.k_q, G.k_Omega,
                G.L_p, G.L_v, V.mass, V.gravity, J1, J2, J3,
            )
        )  # fmt: skip
        _consts_key = (gains, vehicle)
    return _consts


def law(gains, vehicle, x, p, Q, omega, p_d, p_dot_d, p_ddot_d, p3_d, p4_d):
    """Evaluate the law; returns (ControlOutput, state derivative as a list of 15 floats).

    The compiled form when built (:data:`COMPILED`), else :func:`law_python`; the same values.
    """
    if _claw is not None:
        r = _claw.law(
            constants(gains, vehicle), x, p, Q, omega, p_d, p_dot_d, p_ddot_d, p3_d, p4_d
        )
        if r is not None:
            T, tau, raw, x_dot = r
            return ControlOutput(T, tau, Diagnostics(*raw)), x_dot
        # None: condition (8) fails; the Python form raises the ExtractionError that says so
    return law_python(gains, vehicle, x, p, Q, omega, p_d, p_dot_d, p_ddot_d, p3_d, p4_d)


def law_python(gains, vehicle, x, p, Q, omega, p_d, p_dot_d, p_ddot_d, p3_d, p4_d):
    """:func:`law` in Python: the spec of the compiled form."""
    G = gains
    kp, kd, lam, k1, k2 = G.k_p, G.k_d, G.lam, G.k_theta1, G.k_theta2
    kb, kq, kO, Lp, Lv = G.k_beta, G.k_q, G.k_Omega, G.L_p, G.L_v
    m, g = vehicle.mass, vehicle.gravity
    J1, J2, J3 = vehicle.inertia

    th1, th2, th3, td1, td2, td3, ps1, ps2, ps3, xh1, xh2, xh3, up1, up2, up3 = x
    p1, p2, p3 = _fl(p)
    q1, q2, q3, eta = Q
    w1, w2, w3 = _fl(omega)
    pd1, pd2, pd3 = _fl(p_d)
    vd1, vd2, vd3 = _fl(p_dot_d)
    ad1, ad2, ad3 = _fl(p_ddot_d)
    jd1, jd2, jd3 = _fl(p3_d)
    sd1, sd2, sd3 = _fl(p4_d)

    # (2), (15)
    e1, e2, e3 = p1 - pd1, p2 - pd2, p3 - pd3
    xi1, xi2, xi3 = e1 - th1, e2 - th2, e3 - th3
    # (22), (21)
    tt1, tt2, tt3 = _tanh(th1), _tanh(th2), _tanh(th3)
    tv1, tv2, tv3 = _tanh(td1), _tanh(td2), _tanh(td3)
    s1 = -k1 * tt1 - k2 * tv1
    s2 = -k1 * tt2 - k2 * tv2
    s3 = -k1 * tt3 - k2 * tv3
    tdd1 = s1 + kp * xi1 + kd * (xi1 - ps1)
    tdd2 = s2 + kp * xi2 + kd * (xi2 - ps2)
    tdd3 = s3 + kp * xi3 + kd * (xi3 - ps3)
    mu1, mu2, mu3 = ad1 + s1, ad2 + s2, ad3 + s3
    # (6)-(7)
    gm = g - mu3
    g1 = _sqrt(mu1 * mu1 + mu2 * mu2 + gm * gm)
    arg = 0.5 + 0.5 * gm / g1 if g1 > 0.0 else 0.0
    if g1 <= 1e-12 or arg <= 1e-15:
        raise ExtractionError(
            f'F = ({mu1:.6g}, {mu2:.6g}, {mu3:.6g}) m/s^2 violates condition (8) '
            f'(F = (0, 0, x), x >= g = {g}): '
            'thrust and attitude cannot be extracted; '
            'check Assumption 1 for the gains and trajectory'
        )
    T = m * g1
    etad = _sqrt(arg)
    c = 1.0 / (2.0 * g1 * etad)
    qa, qb_ = c * mu2, -c * mu1  # q_d = (qa, qb_, 0)
    # (A.1): F_dot
    h1, h2, h3 = 1.0 - tt1 * tt1, 1.0 - tt2 * tt2, 1.0 - tt3 * tt3
    hv1, hv2, hv3 = 1.0 - tv1 * tv1, 1.0 - tv2 * tv2, 1.0 - tv3 * tv3
    Fd1 = jd1 - k1 * h1 * td1 - k2 * hv1 * tdd1
    Fd2 = jd2 - k1 * h2 * td2 - k2 * hv2 * tdd2
    Fd3 = jd3 - k1 * h3 * td3 - k2 * hv3 * tdd3
    # (10), (9)
    g2 = g1 + gm
    den = 1.0 / (g1 * g1 * g2)
    N11, N12, N13 = -mu1 * mu2, -mu2 * mu2 + g1 * g2, mu2 * g2
    N21, N22, N23 = mu1 * mu1 - g1 * g2, mu1 * mu2, -mu1 * g2
    N31, N32 = mu2 * g1, -mu1 * g1
    X11, X12, X13 = N11 * den, N12 * den, N13 * den
    X21, X22, X23 = N21 * den, N22 * den, N23 * den
    X31, X32 = N31 * den, N32 * den
    wd1 = X11 * Fd1 + X12 * Fd2 + X13 * Fd3
    wd2 = X21 * Fd1 + X22 * Fd2 + X23 * Fd3
    wd3 = X31 * Fd1 + X32 * Fd2
    # (11): Q~ = Q_d^-1 . Q, rotation.multiply_scalar written out for q_d3 = 0 (4 products
    # fewer); kept inline, in this rounding, so recorded bags replay bit for bit.
    # test/core/test_rotation.py pins it to multiply_scalar.
    qt1 = etad * q1 - eta * qa - qb_ * q3
    qt2 = etad * q2 - eta * qb_ + qa * q3
    qt3 = etad * q3 - (qa * q2 - qb_ * q1)
    et = etad * eta + qa * q1 + qb_ * q2
    Rt11, Rt12, Rt13, Rt21, Rt22, Rt23, Rt31, Rt32, Rt33 = rotation_scalar(qt1, qt2, qt3, et)
    R11, R12, R13, R21, R22, R23, R31, R32, R33 = rotation_scalar(q1, q2, q3, eta)
    # (13)
    Rwd1 = Rt11 * wd1 + Rt12 * wd2 + Rt13 * wd3
    Rwd2 = Rt21 * wd1 + Rt22 * wd2 + Rt23 * wd3
    Rwd3 = Rt31 * wd1 + Rt32 * wd2 + Rt33 * wd3
    wt1, wt2, wt3 = w1 - Rwd1, w2 - Rwd2, w3 - Rwd3
    # (14): f = 2 R(Q)^T (q_bar x q~), q_bar = (q~2, -q~1, -eta~)
    b1, b2, b3 = qt2, -qt1, -et
    c1 = b2 * qt3 - b3 * qt2
    c2 = b3 * qt1 - b1 * qt3
    c3 = b1 * qt2 - b2 * qt1
    f1 = 2.0 * (R11 * c1 + R21 * c2 + R31 * c3)
    f2 = 2.0 * (R12 * c1 + R22 * c2 + R32 * c3)
    f3 = 2.0 * (R13 * c1 + R23 * c2 + R33 * c3)
    # (28)
    xt1, xt2, xt3 = xh1 - xi1, xh2 - xi2, xh3 - xi3
    zh1, zh2, zh3 = up1 - Lp * xt1, up2 - Lp * xt2, up3 - Lp * xt3
    # (35): beta = -k_beta q~ + (2T/(k_q m)) S(q_bar)^T R(Q) upsilon;  S(a)^T b = -(a x b)
    u1 = R11 * up1 + R12 * up2 + R13 * up3
    u2 = R21 * up1 + R22 * up2 + R23 * up3
    u3 = R31 * up1 + R32 * up2 + R33 * up3
    cT = 2.0 * T / (kq * m)
    be1 = -kb * qt1 - cT * (b2 * u3 - b3 * u2)
    be2 = -kb * qt2 - cT * (b3 * u1 - b1 * u3)
    be3 = -kb * qt3 - cT * (b1 * u2 - b2 * u1)
    # (26)
    O1, O2, O3 = wt1 - be1, wt2 - be2, wt3 - be3
    # (34), (A.2)
    psd1, psd2, psd3 = lam * (xi1 - ps1), lam * (xi2 - ps2), lam * (xi3 - ps3)
    tddd1 = -k1 * h1 * td1 - k2 * hv1 * tdd1 - kd * psd1
    tddd2 = -k1 * h2 * td2 - k2 * hv2 * tdd2 - kd * psd2
    tddd3 = -k1 * h3 * td3 - k2 * hv3 * tdd3 - kd * psd3
    Fdd1 = (
        sd1
        - k1 * (-2.0 * td1 * h1 * tt1 * td1 + h1 * tdd1)
        - k2 * (-2.0 * tdd1 * hv1 * tv1 * tdd1 + hv1 * tddd1)
    )
    Fdd2 = (
        sd2
        - k1 * (-2.0 * td2 * h2 * tt2 * td2 + h2 * tdd2)
        - k2 * (-2.0 * tdd2 * hv2 * tv2 * tdd2 + hv2 * tddd2)
    )
    Fdd3 = (
        sd3
        - k1 * (-2.0 * td3 * h3 * tt3 * td3 + h3 * tdd3)
        - k2 * (-2.0 * tdd3 * hv3 * tv3 * tdd3 + hv3 * tddd3)
    )
    g1d = (mu1 * Fd1 + mu2 * Fd2 - gm * Fd3) / g1
    g2d = g1d - Fd3
    Nd11 = -(Fd1 * mu2 + mu1 * Fd2)
    Nd12 = -2.0 * mu2 * Fd2 + g1d * g2 + g1 * g2d
    Nd13 = Fd2 * g2 + mu2 * g2d
    Nd21 = 2.0 * mu1 * Fd1 - g1d * g2 - g1 * g2d
    Nd22 = -Nd11
    Nd23 = -Fd1 * g2 - mu1 * g2d
    Nd31 = Fd2 * g1 + mu2 * g1d
    Nd32 = -Fd1 * g1 - mu1 * g1d
    k = 2.0 * g1d / g1 + g2d / g2
    Y11, Y12, Y13 = (Nd11 - N11 * k) * den, (Nd12 - N12 * k) * den, (Nd13 - N13 * k) * den
    Y21, Y22, Y23 = (Nd21 - N21 * k) * den, (Nd22 - N22 * k) * den, (Nd23 - N23 * k) * den
    Y31, Y32 = (Nd31 - N31 * k) * den, (Nd32 - N32 * k) * den
    P11 = Y11 * Fd1 + Y12 * Fd2 + Y13 * Fd3 + X11 * Fdd1 + X12 * Fdd2 + X13 * Fdd3
    P12 = Y21 * Fd1 + Y22 * Fd2 + Y23 * Fd3 + X21 * Fdd1 + X22 * Fdd2 + X23 * Fdd3
    P13 = Y31 * Fd1 + Y32 * Fd2 + X31 * Fdd1 + X32 * Fdd2
    # (A.3): Psi2 = k_theta2 (k_p + k_d) Xi h(theta_dot)
    c4 = k2 * (kp + kd)
    a1, a2, a3 = c4 * hv1, c4 * hv2, c4 * hv3
    S11, S12, S13 = X11 * a1, X12 * a2, X13 * a3
    S21, S22, S23 = X21 * a1, X22 * a2, X23 * a3
    S31, S32 = X31 * a1, X32 * a2
    # (27): H and Gamma = J R(Q~) Psi2
    Jw1, Jw2, Jw3 = J1 * w1, J2 * w2, J3 * w3
    x1 = wt2 * Rwd3 - wt3 * Rwd2
    x2 = wt3 * Rwd1 - wt1 * Rwd3
    x3 = wt1 * Rwd2 - wt2 * Rwd1
    RP1 = Rt11 * P11 + Rt12 * P12 + Rt13 * P13
    RP2 = Rt21 * P11 + Rt22 * P12 + Rt23 * P13
    RP3 = Rt31 * P11 + Rt32 * P12 + Rt33 * P13
    H1 = (w2 * Jw3 - w3 * Jw2) - J1 * x1 + J1 * RP1
    H2 = (w3 * Jw1 - w1 * Jw3) - J2 * x2 + J2 * RP2
    H3 = (w1 * Jw2 - w2 * Jw1) - J3 * x3 + J3 * RP3
    G11 = J1 * (Rt11 * S11 + Rt12 * S21 + Rt13 * S31)
    G12 = J1 * (Rt11 * S12 + Rt12 * S22 + Rt13 * S32)
    G13 = J1 * (Rt11 * S13 + Rt12 * S23)
    G21 = J2 * (Rt21 * S11 + Rt22 * S21 + Rt23 * S31)
    G22 = J2 * (Rt21 * S12 + Rt22 * S22 + Rt23 * S32)
    G23 = J2 * (Rt21 * S13 + Rt22 * S23)
    G31 = J3 * (Rt31 * S11 + Rt32 * S21 + Rt33 * S31)
    G32 = J3 * (Rt31 * S12 + Rt32 * S22 + Rt33 * S32)
    G33 = J3 * (Rt31 * S13 + Rt32 * S23)
    # (28): Phi = F - theta_ddot - p_ddot_d - (T/m) f;
    #       upsilon_dot = Phi + Gamma^T Omega - L_v^2 xi~
    Lv2 = Lv * Lv
    ud1 = mu1 - tdd1 - ad1 - g1 * f1 + (G11 * O1 + G21 * O2 + G31 * O3) - Lv2 * xt1
    ud2 = mu2 - tdd2 - ad2 - g1 * f2 + (G12 * O1 + G22 * O2 + G32 * O3) - Lv2 * xt2
    ud3 = mu3 - tdd3 - ad3 - g1 * f3 + (G13 * O1 + G23 * O2 + G33 * O3) - Lv2 * xt3
    # beta_dot (derivation §3.7)
    qtd1, qtd2, qtd3, etd = kinematics_scalar(qt1, qt2, qt3, et, wt1, wt2, wt3)  # (12)
    bd1, bd2, bd3 = qtd2, -qtd1, -etd
    Tdot = m * g1d
    # r = Tdot u + T (-w x u) + T R(Q) upsilon_dot,
    # then beta_dot = -kb q~' - c [q_bar x r + T q_bar' x u]
    Ru1 = R11 * ud1 + R12 * ud2 + R13 * ud3
    Ru2 = R21 * ud1 + R22 * ud2 + R23 * ud3
    Ru3 = R31 * ud1 + R32 * ud2 + R33 * ud3
    r1 = Tdot * u1 - T * (w2 * u3 - w3 * u2) + T * Ru1
    r2 = Tdot * u2 - T * (w3 * u1 - w1 * u3) + T * Ru2
    r3 = Tdot * u3 - T * (w1 * u2 - w2 * u1) + T * Ru3
    cc = 2.0 / (kq * m)
    bt1 = -kb * qtd1 - cc * ((b2 * r3 - b3 * r2) + T * (bd2 * u3 - bd3 * u2))
    bt2 = -kb * qtd2 - cc * ((b3 * r1 - b1 * r3) + T * (bd3 * u1 - bd1 * u3))
    bt3 = -kb * qtd3 - cc * ((b1 * r2 - b2 * r1) + T * (bd1 * u2 - bd2 * u1))
    # (32)
    y1, y2, y3 = zh1 + Lv * xt1, zh2 + Lv * xt2, zh3 + Lv * xt3
    tau1 = H1 + J1 * bt1 - kq * qt1 - kO * O1 - (G11 * y1 + G12 * y2 + G13 * y3)
    tau2 = H2 + J2 * bt2 - kq * qt2 - kO * O2 - (G21 * y1 + G22 * y2 + G23 * y3)
    tau3 = H3 + J3 * bt3 - kq * qt3 - kO * O3 - (G31 * y1 + G32 * y2 + G33 * y3)

    diag = Diagnostics.from_floats(
        (e1, e2, e3),
        (mu1, mu2, mu3),
        T,
        (qa, qb_, 0.0, etad),
        (wd1, wd2, wd3),
        (qt1, qt2, qt3, et),
        (wt1, wt2, wt3),
        (be1, be2, be3),
        (O1, O2, O3),
        (th1, th2, th3),
        (td1, td2, td3),
        (ps1, ps2, ps3),
        (xh1, xh2, xh3),
        (up1, up2, up3),
        (zh1, zh2, zh3),
        (zh1 + td1 + vd1, zh2 + td2 + vd2, zh3 + td3 + vd3),
        (P11, P12, P13),
        ((S11, S12, S13), (S21, S22, S23), (S31, S32, 0.0)),
        (bt1, bt2, bt3),
    )
    x_dot = [td1, td2, td3, tdd1, tdd2, tdd3, psd1, psd2, psd3, zh1, zh2, zh3, ud1, ud2, ud3]
    return ControlOutput(T, (tau1, tau2, tau3), diag), x_dot
