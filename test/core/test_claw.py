"""The compiled law (core/_claw.c) against its spec, the Python form (core/_fastlaw.law_python):
the same doubles, bit for bit, so a run, a bag and its replay do not depend on which form ran."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario
from vtol_tracking.core import _fastlaw
from vtol_tracking.core.controller import ExtractionError
from vtol_tracking.core.gains import Gains
from vtol_tracking.core.simulate import simulate

CONFIG = Path(__file__).resolve().parents[2] / 'config'

SCEN = load_scenario(CONFIG / 'paper.yaml')
G, V = SCEN.gains, SCEN.vehicle

#: a C compiler and the Python headers: what setup.py needs to build the compiled form
CAN_BUILD = (
    shutil.which('cc') is not None
    and (Path(sysconfig.get_paths()['include']) / 'Python.h').is_file()
)
needs_claw = pytest.mark.skipif(
    not _fastlaw.BUILT and not CAN_BUILD,
    reason='no C compiler or Python headers here: the compiled form cannot have been built',
)


@pytest.fixture
def claw():
    """The compiled module (skips where it is disabled by VTOL_TRACKING_PURE_PYTHON)."""
    if _fastlaw._claw is None:
        pytest.skip('disabled by VTOL_TRACKING_PURE_PYTHON')
    return _fastlaw._claw


def _bits(result) -> str:
    """Every number of a law result, exactly (repr of a float is exact; -0.0 != 0.0)."""
    out, x_dot = result
    return repr((out.thrust, out.tau, out.diag.raw_values(), x_dot))


def _random_inputs(rng, n):
    for _ in range(n):
        scale = rng.choice([1e-3, 1.0, 10.0])
        x = (rng.normal(size=15) * scale).tolist()
        Q = rng.normal(size=4)
        Q = tuple((Q / np.linalg.norm(Q)).tolist())
        p, w, pd, vd, ad, jd, sd = (
            tuple((rng.normal(size=3) * rng.choice([0.1, 1.0, 5.0])).tolist()) for _ in range(7)
        )
        yield x, p, Q, w, pd, vd, ad, jd, sd


@needs_claw
def test_the_compiled_form_is_built_where_a_compiler_is():
    # setup.py builds it as an optional extension: a silent build failure would lose the speed
    if os.environ.get('VTOL_TRACKING_PURE_PYTHON', '') not in ('', '0'):
        pytest.skip('VTOL_TRACKING_PURE_PYTHON is set')
    assert _fastlaw._claw is not None, 'core/_claw.c was not built: pip install -e . again'
    assert _fastlaw.COMPILED


@needs_claw
def test_compiled_and_python_forms_give_the_same_doubles_at_random_states(claw):
    rng = np.random.default_rng(7)
    c = _fastlaw.constants(G, V)
    for args in _random_inputs(rng, 3000):
        compiled = repr(claw.law(c, *args))  # (T, tau, diagnostics values, x_dot)
        assert compiled == _bits(_fastlaw.law_python(G, V, *args))


@needs_claw
def test_compiled_form_reads_numpy_inputs_as_the_python_form_does(claw):
    rng = np.random.default_rng(3)
    x, p, Q, w, pd, vd, ad, jd, sd = next(_random_inputs(rng, 1))
    arrays = [np.array(v) for v in (p, Q, w, pd, vd, ad, jd, sd)]
    r = claw.law(_fastlaw.constants(G, V), x, *arrays)
    assert repr(r[0]) == repr(_fastlaw.law_python(G, V, x, *arrays)[0].thrust)
    with pytest.raises(ValueError, match='p_d: expected 3 values'):
        claw.law(_fastlaw.constants(G, V), x, p, Q, w, (1.0, 2.0), vd, ad, jd, sd)


@needs_claw
def test_condition_8_violated_raises_the_same_error_in_both_forms():
    # F = (0, 0, g): the thrust direction cannot be extracted (8); the compiled form defers to
    # the Python form for the message
    x = [0.0] * 15
    zero = (0.0, 0.0, 0.0)
    # p_ddot_d = (0, 0, g) at rest: mu = (0, 0, g), so F = g e3 - mu = 0
    args = (x, zero, (0.0, 0.0, 0.0, 1.0), zero, zero, zero, (0.0, 0.0, V.gravity), zero, zero)
    with pytest.raises(ExtractionError, match='violates condition') as a:
        _fastlaw.law(G, V, *args)
    with pytest.raises(ExtractionError) as b:
        _fastlaw.law_python(G, V, *args)
    assert str(a.value) == str(b.value)


def _python_form(fn):
    """fn() on the Python form."""
    was = _fastlaw.set_compiled(False)
    try:
        return fn()
    finally:
        _fastlaw.set_compiled(was)


def _both_forms(fn):
    """(fn() on the Python form, fn() on the compiled one: the ``claw`` fixture's)."""
    return _python_form(fn), fn()


def _ctl_bits(ctl, out) -> str:
    return repr((out.thrust, out.tau, out.diag.raw_values(), ctl._x, ctl._x_dot, ctl._Q_prev))


@needs_claw
def test_the_compiled_step_integrates_lifts_and_evaluates_as_the_python_path(claw):
    # the Euler step, the normalization, the sign lift and the law in one call: the same
    # doubles as VelocityFreeController's Python path, through gaps, sign flips and a first
    # sample with eta < 0
    from vtol_tracking.core.controller import VelocityFreeController
    from vtol_tracking.core.trajectory import Reference

    rng = np.random.default_rng(11)
    py_ctl = VelocityFreeController(G, V, max_dt=0.05)
    c_ctl = VelocityFreeController(G, V, max_dt=0.05)
    t = 0.0
    for k, (_, p, Q, w, pd, vd, ad, jd, sd) in enumerate(_random_inputs(rng, 600)):
        t += float(rng.choice([0.0, 0.002, 0.01, 0.2]))  # 0.2 s: a gap
        Q = tuple(-c * 1.3 for c in Q) if k % 3 == 0 else Q  # unnormalized, the other sign
        if k == 0:
            Q = (0.1, 0.2, 0.3, -0.9)
        ref = Reference(t, pd, vd, ad, jd, sd, 0.0)
        try:
            py = _python_form(lambda: _ctl_bits(py_ctl, py_ctl.step(t, p, Q, w, ref)))
        except ExtractionError:  # (8) at this random state: the compiled step raises it too
            with pytest.raises(ExtractionError):
                c_ctl.step(t, p, Q, w, ref)
            continue
        c = _ctl_bits(c_ctl, c_ctl.step(t, p, Q, w, ref))
        assert py == c, k
    assert py_ctl.gaps == c_ctl.gaps > 0


@needs_claw
def test_a_degenerate_quaternion_raises_the_python_paths_error_from_the_compiled_step(claw):
    from vtol_tracking.core.controller import VelocityFreeController
    from vtol_tracking.core.trajectory import Reference

    zero = (0.0, 0.0, 0.0)
    ref = Reference(0.0, zero, zero, zero, zero, zero, 0.0)
    errors = _both_forms(
        lambda: pytest.raises(ValueError, VelocityFreeController(G, V).step, 0.0, zero,
                              (0.0, 0.0, 0.0, 0.0), zero, ref)
    )  # fmt: skip
    assert str(errors[0].value) == str(errors[1].value)
    assert 'not a valid rotation' in str(errors[1].value)


@needs_claw
def test_the_compiled_taylor_polynomial_gives_the_python_doubles(claw):
    from vtol_tracking.core.supervisor import _distance_to_taylor
    from vtol_tracking.core.trajectory import Reference, extrapolate_fast

    rng = np.random.default_rng(13)
    for _ in range(2000):
        scale = rng.choice([1e-3, 1.0, 30.0])
        vecs = [tuple((rng.normal(size=3) * scale).tolist()) for _ in range(6)]
        if rng.random() < 0.3:  # snap alone: p = d^4/24 s shows every bit of the d**4 term
            vecs[:4] = [(0.0, 0.0, 0.0)] * 4
        ref = Reference(float(rng.uniform(0, 100)), *vecs[:5], float(rng.normal()))
        t = ref.t + float(rng.choice([-1.0, 1.0]) * rng.choice([1e-4, 0.004, 0.02, 0.5]))
        py, c = _both_forms(lambda: repr(dataclasses.astuple(extrapolate_fast(ref, t))))
        assert py == c
        py, c = _both_forms(lambda: repr(_distance_to_taylor(vecs[5], ref, t - ref.t)))
        assert py == c


def test_new_gains_reach_the_compiled_form():
    # constants() caches by the gains object: a new Gains (set_gains) must not reuse the old
    rng = np.random.default_rng(5)
    args = next(_random_inputs(rng, 1))
    g2 = Gains.from_dict({**G.to_dict(), 'k_q': G.k_q * 2.0})
    a, b = _fastlaw.law(G, V, *args), _fastlaw.law(g2, V, *args)
    assert a[0].tau != b[0].tau
    assert _bits(b) == _bits(_fastlaw.law_python(g2, V, *args))


def test_set_compiled_switches_the_form_and_restores_it():
    was = _fastlaw.set_compiled(False)
    try:
        assert not _fastlaw.COMPILED and _fastlaw._claw is None
        assert _fastlaw.set_compiled(True) is False
        assert _fastlaw.COMPILED is _fastlaw.BUILT
    finally:
        _fastlaw.set_compiled(was)


def test_paper_run_is_bit_identical_with_the_pure_python_form():
    """The whole paper scenario, 3 s at 1 kHz, in a child process with
    VTOL_TRACKING_PURE_PYTHON=1 and in this one: the same final state, bit for bit."""
    code = (
        'import sys; sys.path.insert(0, sys.argv[1])\n'
        'from vtol_tracking.config import load_scenario\n'
        'from vtol_tracking.core import _fastlaw\n'
        'from vtol_tracking.core.simulate import simulate\n'
        'print(_fastlaw.COMPILED)\n'
        f's = load_scenario({str(CONFIG / "paper.yaml")!r})\n'
        'r = simulate(s, duration=3.0, control_rate=1000.0)\n'
        'print(repr((r.p.tolist(), r.tau.tolist(), r.thrust.tolist(), r.vhat.tolist())))\n'
    )
    root = str(CONFIG.parent)
    env = {**os.environ, 'VTOL_TRACKING_PURE_PYTHON': '1'}
    out = subprocess.run(
        [sys.executable, '-c', code, root], env=env, capture_output=True, text=True, check=True
    ).stdout.split('\n')
    assert out[0] == 'False'
    r = simulate(SCEN, duration=3.0, control_rate=1000.0)
    assert out[1] == repr((r.p.tolist(), r.tau.tolist(), r.thrust.tolist(), r.vhat.tolist()))
