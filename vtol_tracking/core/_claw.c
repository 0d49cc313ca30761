/* Compiled form of vtol_tracking/core/_fastlaw.py: the law of Theorem 1 on C doubles.
 *
 * An optional accelerator, as CPython's _heapq is to heapq: _fastlaw.law calls it when it is
 * built and the Python form otherwise. _fastlaw.py is the spec. This file repeats its
 * expressions one for one, in the same order and association, so every result is the same
 * double (IEEE 754 binary64 with round to nearest, tanh and sqrt from the same libm). It must
 * be compiled without contracting a*b+c into fused multiply-adds (-ffp-contract=off; setup.py)
 * and without -ffast-math. test/core/test_claw.py checks the two forms bit for bit.
 *
 * law(consts, x, p, Q, omega, p_d, p_dot_d, p_ddot_d, p3_d, p4_d)
 *   consts: (k_p, k_d, lambda, k_theta1, k_theta2, k_beta, k_q, k_Omega, L_p, L_v,
 *            m, g, J1, J2, J3) floats; x: the 15 states; the rest 3 or 4 numbers each.
 *   -> (T, (tau1, tau2, tau3), the 19 diagnostics values, x_dot list of 15), or None when
 *      condition (8) fails (the Python form then raises ExtractionError with its message).
 * step(...): the same after controller.VelocityFreeController.step's Euler step and
 *   quaternion lift; extrapolate(...) and distance_to_taylor(...): the reference's Taylor
 *   polynomial (trajectory.extrapolate_fast, supervisor._distance_to_taylor). Each repeats its
 *   Python spec the same way, and test_claw.py checks each bit for bit.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

static int read_n(PyObject *o, double *out, Py_ssize_t n, const char *what)
{
    if (PyTuple_CheckExact(o) && PyTuple_GET_SIZE(o) == n) {  /* immutable: read in place */
        for (Py_ssize_t i = 0; i < n; i++) {
            out[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(o, i));
            if (out[i] == -1.0 && PyErr_Occurred()) {
                return -1;
            }
        }
        return 0;
    }
    if (PyList_CheckExact(o) && PyList_GET_SIZE(o) == n) {
        for (Py_ssize_t i = 0; i < n; i++) {
            if (PyList_GET_SIZE(o) != n) {  /* an item's __float__ may change the list */
                PyErr_Format(PyExc_ValueError, "%s changed size while read", what);
                return -1;
            }
            PyObject *item = PyList_GET_ITEM(o, i);
            Py_INCREF(item);
            out[i] = PyFloat_AsDouble(item);
            Py_DECREF(item);
            if (out[i] == -1.0 && PyErr_Occurred()) {
                return -1;
            }
        }
        return 0;
    }
    /* numpy arrays and other sequences: slower, same values */
    PyObject *seq = PySequence_Fast(o, what);
    if (seq == NULL) {
        return -1;
    }
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", what, n,
                     PySequence_Fast_GET_SIZE(seq));
        Py_DECREF(seq);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(items[i]);
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
    }
    Py_DECREF(seq);
    return 0;
}

/* rotation.rotation_scalar: R(Q) row-major, inertial -> body, the same expressions */
static void rotation_scalar(double q1, double q2, double q3, double eta, double R[9])
{
    const double s = eta * eta - q1 * q1 - q2 * q2 - q3 * q3;
    R[0] = s + 2.0 * q1 * q1;
    R[1] = 2.0 * q1 * q2 + 2.0 * eta * q3;
    R[2] = 2.0 * q1 * q3 - 2.0 * eta * q2;
    R[3] = 2.0 * q2 * q1 - 2.0 * eta * q3;
    R[4] = s + 2.0 * q2 * q2;
    R[5] = 2.0 * q2 * q3 + 2.0 * eta * q1;
    R[6] = 2.0 * q3 * q1 + 2.0 * eta * q2;
    R[7] = 2.0 * q3 * q2 - 2.0 * eta * q1;
    R[8] = s + 2.0 * q3 * q3;
}

#define V3(a, b, c) Py_BuildValue("(ddd)", (a), (b), (c))

/* The law on doubles: (T, tau, diagnostics, x_dot), None when condition (8) fails, NULL on
 * error. C: the 15 constants; x: the 15 states; the rest 3 (Q: 4) values each. */
static PyObject *law_eval(const double *C, const double *x, const double *P, const double *Q,
                          const double *W, const double *PD, const double *VD, const double *AD,
                          const double *JD, const double *SD)
{
    const double kp = C[0], kd = C[1], lam = C[2], k1 = C[3], k2 = C[4];
    const double kb = C[5], kq = C[6], kO = C[7], Lp = C[8], Lv = C[9];
    const double m = C[10], g = C[11], J1 = C[12], J2 = C[13], J3 = C[14];
    const double th1 = x[0], th2 = x[1], th3 = x[2], td1 = x[3], td2 = x[4], td3 = x[5];
    const double ps1 = x[6], ps2 = x[7], ps3 = x[8], xh1 = x[9], xh2 = x[10], xh3 = x[11];
    const double up1 = x[12], up2 = x[13], up3 = x[14];
    const double p1 = P[0], p2 = P[1], p3 = P[2];
    const double q1 = Q[0], q2 = Q[1], q3 = Q[2], eta = Q[3];
    const double w1 = W[0], w2 = W[1], w3 = W[2];
    const double pd1 = PD[0], pd2 = PD[1], pd3 = PD[2];
    const double vd1 = VD[0], vd2 = VD[1], vd3 = VD[2];
    const double ad1 = AD[0], ad2 = AD[1], ad3 = AD[2];
    const double jd1 = JD[0], jd2 = JD[1], jd3 = JD[2];
    const double sd1 = SD[0], sd2 = SD[1], sd3 = SD[2];

    /* (2), (15) */
    const double e1 = p1 - pd1, e2 = p2 - pd2, e3 = p3 - pd3;
    const double xi1 = e1 - th1, xi2 = e2 - th2, xi3 = e3 - th3;
    /* (22), (21) */
    const double tt1 = tanh(th1), tt2 = tanh(th2), tt3 = tanh(th3);
    const double tv1 = tanh(td1), tv2 = tanh(td2), tv3 = tanh(td3);
    const double s1 = -k1 * tt1 - k2 * tv1;
    const double s2 = -k1 * tt2 - k2 * tv2;
    const double s3 = -k1 * tt3 - k2 * tv3;
    const double tdd1 = s1 + kp * xi1 + kd * (xi1 - ps1);
    const double tdd2 = s2 + kp * xi2 + kd * (xi2 - ps2);
    const double tdd3 = s3 + kp * xi3 + kd * (xi3 - ps3);
    const double mu1 = ad1 + s1, mu2 = ad2 + s2, mu3 = ad3 + s3;
    /* (6)-(7) */
    const double gm = g - mu3;
    const double g1 = sqrt(mu1 * mu1 + mu2 * mu2 + gm * gm);
    const double arg = g1 > 0.0 ? 0.5 + 0.5 * gm / g1 : 0.0;
    if (g1 <= 1e-12 || arg <= 1e-15) {
        /* the Python form raises ExtractionError here (a NaN g1 gives arg = 0 in both) */
        Py_RETURN_NONE;
    }
    const double T = m * g1;
    const double etad = sqrt(arg);
    const double c = 1.0 / (2.0 * g1 * etad);
    const double qa = c * mu2, qb_ = -c * mu1;
    /* (A.1): F_dot */
    const double h1 = 1.0 - tt1 * tt1, h2 = 1.0 - tt2 * tt2, h3 = 1.0 - tt3 * tt3;
    const double hv1 = 1.0 - tv1 * tv1, hv2 = 1.0 - tv2 * tv2, hv3 = 1.0 - tv3 * tv3;
    const double Fd1 = jd1 - k1 * h1 * td1 - k2 * hv1 * tdd1;
    const double Fd2 = jd2 - k1 * h2 * td2 - k2 * hv2 * tdd2;
    const double Fd3 = jd3 - k1 * h3 * td3 - k2 * hv3 * tdd3;
    /* (10), (9) */
    const double g2 = g1 + gm;
    const double den = 1.0 / (g1 * g1 * g2);
    const double N11 = -mu1 * mu2, N12 = -mu2 * mu2 + g1 * g2, N13 = mu2 * g2;
    const double N21 = mu1 * mu1 - g1 * g2, N22 = mu1 * mu2, N23 = -mu1 * g2;
    const double N31 = mu2 * g1, N32 = -mu1 * g1;
    const double X11 = N11 * den, X12 = N12 * den, X13 = N13 * den;
    const double X21 = N21 * den, X22 = N22 * den, X23 = N23 * den;
    const double X31 = N31 * den, X32 = N32 * den;
    const double wd1 = X11 * Fd1 + X12 * Fd2 + X13 * Fd3;
    const double wd2 = X21 * Fd1 + X22 * Fd2 + X23 * Fd3;
    const double wd3 = X31 * Fd1 + X32 * Fd2;
    /* (11): Q~ = Q_d^-1 . Q */
    const double qt1 = etad * q1 - eta * qa - qb_ * q3;
    const double qt2 = etad * q2 - eta * qb_ + qa * q3;
    const double qt3 = etad * q3 - (qa * q2 - qb_ * q1);
    const double et = etad * eta + qa * q1 + qb_ * q2;
    /* rotation.rotation_scalar of Q~, then of Q */
    double Rt[9], R[9];
    rotation_scalar(qt1, qt2, qt3, et, Rt);
    rotation_scalar(q1, q2, q3, eta, R);
    const double Rt11 = Rt[0], Rt12 = Rt[1], Rt13 = Rt[2], Rt21 = Rt[3], Rt22 = Rt[4];
    const double Rt23 = Rt[5], Rt31 = Rt[6], Rt32 = Rt[7], Rt33 = Rt[8];
    const double R11 = R[0], R12 = R[1], R13 = R[2], R21 = R[3], R22 = R[4], R23 = R[5];
    const double R31 = R[6], R32 = R[7], R33 = R[8];
    /* (13) */
    const double Rwd1 = Rt11 * wd1 + Rt12 * wd2 + Rt13 * wd3;
    const double Rwd2 = Rt21 * wd1 + Rt22 * wd2 + Rt23 * wd3;
    const double Rwd3 = Rt31 * wd1 + Rt32 * wd2 + Rt33 * wd3;
    const double wt1 = w1 - Rwd1, wt2 = w2 - Rwd2, wt3 = w3 - Rwd3;
    /* (14): f = 2 R(Q)^T (q_bar x q~), q_bar = (q~2, -q~1, -eta~) */
    const double b1 = qt2, b2 = -qt1, b3 = -et;
    const double c1 = b2 * qt3 - b3 * qt2;
    const double c2 = b3 * qt1 - b1 * qt3;
    const double c3 = b1 * qt2 - b2 * qt1;
    const double f1 = 2.0 * (R11 * c1 + R21 * c2 + R31 * c3);
    const double f2 = 2.0 * (R12 * c1 + R22 * c2 + R32 * c3);
    const double f3 = 2.0 * (R13 * c1 + R23 * c2 + R33 * c3);
    /* (28) */
    const double xt1 = xh1 - xi1, xt2 = xh2 - xi2, xt3 = xh3 - xi3;
    const double zh1 = up1 - Lp * xt1, zh2 = up2 - Lp * xt2, zh3 = up3 - Lp * xt3;
    /* (35) */
    const double u1 = R11 * up1 + R12 * up2 + R13 * up3;
    const double u2 = R21 * up1 + R22 * up2 + R23 * up3;
    const double u3 = R31 * up1 + R32 * up2 + R33 * up3;
    const double cT = 2.0 * T / (kq * m);
    const double be1 = -kb * qt1 - cT * (b2 * u3 - b3 * u2);
    const double be2 = -kb * qt2 - cT * (b3 * u1 - b1 * u3);
    const double be3 = -kb * qt3 - cT * (b1 * u2 - b2 * u1);
    /* (26) */
    const double O1 = wt1 - be1, O2 = wt2 - be2, O3 = wt3 - be3;
    /* (34), (A.2) */
    const double psd1 = lam * (xi1 - ps1), psd2 = lam * (xi2 - ps2), psd3 = lam * (xi3 - ps3);
    const double tddd1 = -k1 * h1 * td1 - k2 * hv1 * tdd1 - kd * psd1;
    const double tddd2 = -k1 * h2 * td2 - k2 * hv2 * tdd2 - kd * psd2;
    const double tddd3 = -k1 * h3 * td3 - k2 * hv3 * tdd3 - kd * psd3;
    const double Fdd1 = sd1 - k1 * (-2.0 * td1 * h1 * tt1 * td1 + h1 * tdd1) -
                        k2 * (-2.0 * tdd1 * hv1 * tv1 * tdd1 + hv1 * tddd1);
    const double Fdd2 = sd2 - k1 * (-2.0 * td2 * h2 * tt2 * td2 + h2 * tdd2) -
                        k2 * (-2.0 * tdd2 * hv2 * tv2 * tdd2 + hv2 * tddd2);
    const double Fdd3 = sd3 - k1 * (-2.0 * td3 * h3 * tt3 * td3 + h3 * tdd3) -
                        k2 * (-2.0 * tdd3 * hv3 * tv3 * tdd3 + hv3 * tddd3);
    const double g1d = (mu1 * Fd1 + mu2 * Fd2 - gm * Fd3) / g1;
    const double g2d = g1d - Fd3;
    const double Nd11 = -(Fd1 * mu2 + mu1 * Fd2);
    const double Nd12 = -2.0 * mu2 * Fd2 + g1d * g2 + g1 * g2d;
    const double Nd13 = Fd2 * g2 + mu2 * g2d;
    const double Nd21 = 2.0 * mu1 * Fd1 - g1d * g2 - g1 * g2d;
    const double Nd22 = -Nd11;
    const double Nd23 = -Fd1 * g2 - mu1 * g2d;
    const double Nd31 = Fd2 * g1 + mu2 * g1d;
    const double Nd32 = -Fd1 * g1 - mu1 * g1d;
    const double k = 2.0 * g1d / g1 + g2d / g2;
    const double Y11 = (Nd11 - N11 * k) * den, Y12 = (Nd12 - N12 * k) * den;
    const double Y13 = (Nd13 - N13 * k) * den;
    const double Y21 = (Nd21 - N21 * k) * den, Y22 = (Nd22 - N22 * k) * den;
    const double Y23 = (Nd23 - N23 * k) * den;
    const double Y31 = (Nd31 - N31 * k) * den, Y32 = (Nd32 - N32 * k) * den;
    const double P11 = Y11 * Fd1 + Y12 * Fd2 + Y13 * Fd3 + X11 * Fdd1 + X12 * Fdd2 + X13 * Fdd3;
    const double P12 = Y21 * Fd1 + Y22 * Fd2 + Y23 * Fd3 + X21 * Fdd1 + X22 * Fdd2 + X23 * Fdd3;
    const double P13 = Y31 * Fd1 + Y32 * Fd2 + X31 * Fdd1 + X32 * Fdd2;
    /* (A.3) */
    const double c4 = k2 * (kp + kd);
    const double a1 = c4 * hv1, a2 = c4 * hv2, a3 = c4 * hv3;
    const double S11 = X11 * a1, S12 = X12 * a2, S13 = X13 * a3;
    const double S21 = X21 * a1, S22 = X22 * a2, S23 = X23 * a3;
    const double S31 = X31 * a1, S32 = X32 * a2;
    /* (27) */
    const double Jw1 = J1 * w1, Jw2 = J2 * w2, Jw3 = J3 * w3;
    const double x1 = wt2 * Rwd3 - wt3 * Rwd2;
    const double x2 = wt3 * Rwd1 - wt1 * Rwd3;
    const double x3 = wt1 * Rwd2 - wt2 * Rwd1;
    const double RP1 = Rt11 * P11 + Rt12 * P12 + Rt13 * P13;
    const double RP2 = Rt21 * P11 + Rt22 * P12 + Rt23 * P13;
    const double RP3 = Rt31 * P11 + Rt32 * P12 + Rt33 * P13;
    const double H1 = (w2 * Jw3 - w3 * Jw2) - J1 * x1 + J1 * RP1;
    const double H2 = (w3 * Jw1 - w1 * Jw3) - J2 * x2 + J2 * RP2;
    const double H3 = (w1 * Jw2 - w2 * Jw1) - J3 * x3 + J3 * RP3;
    const double G11 = J1 * (Rt11 * S11 + Rt12 * S21 + Rt13 * S31);
    const double G12 = J1 * (Rt11 * S12 + Rt12 * S22 + Rt13 * S32);
    const double G13 = J1 * (Rt11 * S13 + Rt12 * S23);
    const double G21 = J2 * (Rt21 * S11 + Rt22 * S21 + Rt23 * S31);
    const double G22 = J2 * (Rt21 * S12 + Rt22 * S22 + Rt23 * S32);
    const double G23 = J2 * (Rt21 * S13 + Rt22 * S23);
    const double G31 = J3 * (Rt31 * S11 + Rt32 * S21 + Rt33 * S31);
    const double G32 = J3 * (Rt31 * S12 + Rt32 * S22 + Rt33 * S32);
    const double G33 = J3 * (Rt31 * S13 + Rt32 * S23);
    /* (28): upsilon_dot */
    const double Lv2 = Lv * Lv;
    const double ud1 = mu1 - tdd1 - ad1 - g1 * f1 + (G11 * O1 + G21 * O2 + G31 * O3) - Lv2 * xt1;
    const double ud2 = mu2 - tdd2 - ad2 - g1 * f2 + (G12 * O1 + G22 * O2 + G32 * O3) - Lv2 * xt2;
    const double ud3 = mu3 - tdd3 - ad3 - g1 * f3 + (G13 * O1 + G23 * O2 + G33 * O3) - Lv2 * xt3;
    /* beta_dot; (12) as rotation.kinematics_scalar(qt1, qt2, qt3, et, wt1, wt2, wt3) */
    const double qtd1 = 0.5 * (et * wt1 + qt2 * wt3 - qt3 * wt2);
    const double qtd2 = 0.5 * (et * wt2 + qt3 * wt1 - qt1 * wt3);
    const double qtd3 = 0.5 * (et * wt3 + qt1 * wt2 - qt2 * wt1);
    const double etd = -0.5 * (qt1 * wt1 + qt2 * wt2 + qt3 * wt3);
    const double bd1 = qtd2, bd2 = -qtd1, bd3 = -etd;
    const double Tdot = m * g1d;
    const double Ru1 = R11 * ud1 + R12 * ud2 + R13 * ud3;
    const double Ru2 = R21 * ud1 + R22 * ud2 + R23 * ud3;
    const double Ru3 = R31 * ud1 + R32 * ud2 + R33 * ud3;
    const double r1 = Tdot * u1 - T * (w2 * u3 - w3 * u2) + T * Ru1;
    const double r2 = Tdot * u2 - T * (w3 * u1 - w1 * u3) + T * Ru2;
    const double r3 = Tdot * u3 - T * (w1 * u2 - w2 * u1) + T * Ru3;
    const double cc = 2.0 / (kq * m);
    const double bt1 = -kb * qtd1 - cc * ((b2 * r3 - b3 * r2) + T * (bd2 * u3 - bd3 * u2));
    const double bt2 = -kb * qtd2 - cc * ((b3 * r1 - b1 * r3) + T * (bd3 * u1 - bd1 * u3));
    const double bt3 = -kb * qtd3 - cc * ((b1 * r2 - b2 * r1) + T * (bd1 * u2 - bd2 * u1));
    /* (32) */
    const double y1 = zh1 + Lv * xt1, y2 = zh2 + Lv * xt2, y3 = zh3 + Lv * xt3;
    const double tau1 = H1 + J1 * bt1 - kq * qt1 - kO * O1 - (G11 * y1 + G12 * y2 + G13 * y3);
    const double tau2 = H2 + J2 * bt2 - kq * qt2 - kO * O2 - (G21 * y1 + G22 * y2 + G23 * y3);
    const double tau3 = H3 + J3 * bt3 - kq * qt3 - kO * O3 - (G31 * y1 + G32 * y2 + G33 * y3);

    /* Diagnostics in DIAGNOSTIC_FIELDS order, as _fastlaw builds them */
    PyObject *diag = Py_BuildValue(
        "(NNdNNNNNNNNNNNNNNNN)",
        V3(e1, e2, e3), V3(mu1, mu2, mu3), T,
        Py_BuildValue("(dddd)", qa, qb_, 0.0, etad),
        V3(wd1, wd2, wd3),
        Py_BuildValue("(dddd)", qt1, qt2, qt3, et),
        V3(wt1, wt2, wt3), V3(be1, be2, be3), V3(O1, O2, O3),
        V3(th1, th2, th3), V3(td1, td2, td3), V3(ps1, ps2, ps3), V3(xh1, xh2, xh3),
        V3(up1, up2, up3), V3(zh1, zh2, zh3),
        V3(zh1 + td1 + vd1, zh2 + td2 + vd2, zh3 + td3 + vd3),
        V3(P11, P12, P13),
        Py_BuildValue("((ddd)(ddd)(ddd))", S11, S12, S13, S21, S22, S23, S31, S32, 0.0),
        V3(bt1, bt2, bt3));
    if (diag == NULL) {
        return NULL;
    }
    PyObject *x_dot = Py_BuildValue("[ddddddddddddddd]", td1, td2, td3, tdd1, tdd2, tdd3,
                                    psd1, psd2, psd3, zh1, zh2, zh3, ud1, ud2, ud3);
    if (x_dot == NULL) {
        Py_DECREF(diag);
        return NULL;
    }
    return Py_BuildValue("(dNNN)", T, V3(tau1, tau2, tau3), diag, x_dot);
}

static PyObject *claw_law(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 10) {
        PyErr_SetString(PyExc_TypeError, "law takes 10 arguments");
        return NULL;
    }
    double C[15], x[15], P[3], Q[4], W[3], PD[3], VD[3], AD[3], JD[3], SD[3];
    if (read_n(args[0], C, 15, "consts") || read_n(args[1], x, 15, "x") ||
        read_n(args[2], P, 3, "p") || read_n(args[3], Q, 4, "Q") ||
        read_n(args[4], W, 3, "omega") || read_n(args[5], PD, 3, "p_d") ||
        read_n(args[6], VD, 3, "p_dot_d") || read_n(args[7], AD, 3, "p_ddot_d") ||
        read_n(args[8], JD, 3, "p3_d") || read_n(args[9], SD, 3, "p4_d")) {
        return NULL;
    }
    return law_eval(C, x, P, Q, W, PD, VD, AD, JD, SD);
}

/* controller.VelocityFreeController.step's float path: Euler step of the states, Q normalized
 * and lifted to the sign nearest Q_prev, then the law. None when Q is degenerate or (8) fails
 * (the Python path then raises its error); nothing is changed in place. */
static PyObject *claw_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 13) {
        PyErr_SetString(PyExc_TypeError, "step takes 13 arguments");
        return NULL;
    }
    double C[15], x[15], xd[15], P[3], Q[4], R[4], W[3], PD[3], VD[3], AD[3], JD[3], SD[3];
    const int integrate = args[2] != Py_None, lifted = args[6] != Py_None;
    const double dt = PyFloat_AsDouble(args[3]);
    if (dt == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    if (read_n(args[0], C, 15, "consts") || read_n(args[1], x, 15, "x") ||
        (integrate && read_n(args[2], xd, 15, "x_dot")) || read_n(args[4], P, 3, "p") ||
        read_n(args[5], Q, 4, "Q") || (lifted && read_n(args[6], R, 4, "Q_prev")) ||
        read_n(args[7], W, 3, "omega") || read_n(args[8], PD, 3, "p_d") ||
        read_n(args[9], VD, 3, "p_dot_d") || read_n(args[10], AD, 3, "p_ddot_d") ||
        read_n(args[11], JD, 3, "p3_d") || read_n(args[12], SD, 3, "p4_d")) {
        return NULL;
    }
    if (integrate) {
        for (int i = 0; i < 15; i++) {
            x[i] = x[i] + dt * xd[i];
        }
    }
    /* controller._normalized */
    const double n = sqrt(Q[0] * Q[0] + Q[1] * Q[1] + Q[2] * Q[2] + Q[3] * Q[3]);
    if (!(n > 1e-9 && isfinite(n))) {
        Py_RETURN_NONE;
    }
    double Qn[4] = {Q[0] / n, Q[1] / n, Q[2] / n, Q[3] / n};
    int flip = 0;
    if (!lifted) {  /* controller._first_sign_negative: eta, then q1, q2, q3 */
        const double order[4] = {Qn[3], Qn[0], Qn[1], Qn[2]};
        for (int i = 0; i < 4; i++) {
            if (order[i] != 0.0) {
                flip = order[i] < 0.0;
                break;
            }
        }
    } else {
        flip = Qn[0] * R[0] + Qn[1] * R[1] + Qn[2] * R[2] + Qn[3] * R[3] < 0.0;
    }
    if (flip) {
        for (int i = 0; i < 4; i++) {
            Qn[i] = -Qn[i];
        }
    }
    PyObject *out = law_eval(C, x, P, Qn, W, PD, VD, AD, JD, SD);
    if (out == NULL || out == Py_None) {
        return out;
    }
    PyObject *xl = PyList_New(15);
    if (xl == NULL) {
        Py_DECREF(out);
        return NULL;
    }
    for (int i = 0; i < 15; i++) {
        PyObject *v = PyFloat_FromDouble(x[i]);
        if (v == NULL) {
            Py_DECREF(xl);
            Py_DECREF(out);
            return NULL;
        }
        PyList_SET_ITEM(xl, i, v);
    }
    return Py_BuildValue("(N(dddd)N)", xl, Qn[0], Qn[1], Qn[2], Qn[3], out);
}

/* trajectory.extrapolate_fast and supervisor._distance_to_taylor share these coefficients:
 * d^2/2, d^3/6 and d**4/24 (Python's float ** is libm's pow) */
static void taylor_coefficients(double d, double *d2, double *d3, double *d4)
{
    static volatile double four = 4.0;  /* pow(d, 4.0) stays a libm call, as in CPython */
    *d2 = d * d / 2.0;
    *d3 = d * d * d / 6.0;
    *d4 = pow(d, four) / 24.0;
}

/* p_d(t) of one axis: the 4th-order Taylor polynomial, in the Python forms' order */
static double taylor_position(double d, double d2, double d3, double d4, double p, double v,
                              double a, double j, double s)
{
    return p + d * v + d2 * a + d3 * j + d4 * s;
}

/* extrapolate(d, p, v, a, j, s) -> (p, v, a, j, s) at d s from the sample: trajectory.py's
 * extrapolate_fast on doubles */
static PyObject *claw_extrapolate(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "extrapolate takes 6 arguments");
        return NULL;
    }
    double p[3], v[3], a[3], j[3], s[3], d2, d3, d4;
    const double d = PyFloat_AsDouble(args[0]);
    if ((d == -1.0 && PyErr_Occurred()) || read_n(args[1], p, 3, "p") ||
        read_n(args[2], v, 3, "v") || read_n(args[3], a, 3, "a") ||
        read_n(args[4], j, 3, "j") || read_n(args[5], s, 3, "s")) {
        return NULL;
    }
    taylor_coefficients(d, &d2, &d3, &d4);
    double P[3], V[3], A[3], Jk[3];
    for (int i = 0; i < 3; i++) {
        P[i] = taylor_position(d, d2, d3, d4, p[i], v[i], a[i], j[i], s[i]);
        V[i] = v[i] + d * a[i] + d2 * j[i] + d3 * s[i];
        A[i] = a[i] + d * j[i] + d2 * s[i];
        Jk[i] = j[i] + d * s[i];
    }
    return Py_BuildValue("((ddd)(ddd)(ddd)(ddd)(ddd))", P[0], P[1], P[2], V[0], V[1], V[2],
                         A[0], A[1], A[2], Jk[0], Jk[1], Jk[2], s[0], s[1], s[2]);
}

/* distance_to_taylor(p, d, rp, rv, ra, rj, rs) -> |p - p_d(t)|: supervisor.py's
 * _distance_to_taylor on doubles */
static PyObject *claw_distance_to_taylor(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "distance_to_taylor takes 7 arguments");
        return NULL;
    }
    double p[3], rp[3], rv[3], ra[3], rj[3], rs[3], d2, d3, d4, e[3];
    const double d = PyFloat_AsDouble(args[1]);
    if (read_n(args[0], p, 3, "p") || (d == -1.0 && PyErr_Occurred()) ||
        read_n(args[2], rp, 3, "p_d") || read_n(args[3], rv, 3, "v_d") ||
        read_n(args[4], ra, 3, "a_d") || read_n(args[5], rj, 3, "j_d") ||
        read_n(args[6], rs, 3, "s_d")) {
        return NULL;
    }
    taylor_coefficients(d, &d2, &d3, &d4);
    for (int i = 0; i < 3; i++) {
        e[i] = p[i] - taylor_position(d, d2, d3, d4, rp[i], rv[i], ra[i], rj[i], rs[i]);
    }
    return PyFloat_FromDouble(sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]));
}

static PyMethodDef claw_methods[] = {
    {"law", (PyCFunction)(void (*)(void))claw_law, METH_FASTCALL,
     "law(consts, x, p, Q, omega, p_d, p_dot_d, p_ddot_d, p3_d, p4_d) -> "
     "(T, tau, diagnostics values, x_dot) or None: _fastlaw.law_python on doubles."},
    {"step", (PyCFunction)(void (*)(void))claw_step, METH_FASTCALL,
     "step(consts, x, x_dot or None, dt, p, Q, Q_prev or None, omega, p_d, p_dot_d, p_ddot_d, "
     "p3_d, p4_d) -> (x, Q, law result) or None: VelocityFreeController.step's float path."},
    {"extrapolate", (PyCFunction)(void (*)(void))claw_extrapolate, METH_FASTCALL,
     "extrapolate(d, p, v, a, j, s) -> (p, v, a, j, s): trajectory.extrapolate_fast by d s."},
    {"distance_to_taylor", (PyCFunction)(void (*)(void))claw_distance_to_taylor, METH_FASTCALL,
     "distance_to_taylor(p, d, p_d, v_d, a_d, j_d, s_d) -> |p - p_d(t)|: "
     "supervisor._distance_to_taylor."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef claw_module = {
    PyModuleDef_HEAD_INIT, "_claw",
    "Compiled form of vtol_tracking.core._fastlaw (the same doubles; see _claw.c).", -1,
    claw_methods,
};

PyMODINIT_FUNC PyInit__claw(void)
{
    return PyModule_Create(&claw_module);
}
