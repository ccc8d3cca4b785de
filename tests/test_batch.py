"""The batched nonlinear march: per case bit-identical to the single-case march.

The reference of every case is the same case run alone through ``system.march``
(the compiled single-case kernel, itself held to the numpy loop in
test_aeroelastic.py).  The batched kernel performs the same floating-point
operations in the same order, so the comparison is exact (np.array_equal), not
to a tolerance; only the full-order structured lattice step is a different
algorithm and is compared to round-off.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from aeroplate import ConvergenceError, DivergenceError
from aeroplate.aeroelastic import batch as batch_module
from aeroplate.aeroelastic.batch import BatchCase, march_batch
from aeroplate.aeroelastic.interruptible import KERNEL_LOCK
from aeroplate.aeroelastic.march import start_state
from aeroplate.aeroelastic.operators import compiled_march
from aeroplate.conventions import n_steps as count_steps
from aeroplate.errors import CaseError

EXCLUDING = "slowest-excluding-wake-relaxation"


def _gust(system, speed, duration, amplitude=1e-3, frequency_hz=15.0):
    """A travelling harmonic gust normal-wash at the collocation points (n_steps + 1, n_wing)."""
    dt = system.blocks(speed).dt
    steps = int(round(duration / dt))
    x = system.lattice.layout.collocation_x
    t = np.arange(steps + 1)[:, None] * dt
    return amplitude * np.sin(2 * np.pi * frequency_hz * (t - x[None, :] / speed))


def _single(system, c: BatchCase, **kw):
    """The case run alone; a failure gives the partial result the exception carries."""
    try:
        return system.march(c.speed, c.alpha0_deg, c.duration, initial=c.initial,
                            perturbation=c.perturbation, state=c.state,
                            gust_normalwash=c.gust_normalwash, **kw)
    except ConvergenceError as err:
        return err.last_iterate
    except DivergenceError as err:
        return err.partial


def _assert_identical(a, b):
    assert a.q.shape == b.q.shape
    assert np.array_equal(a.q, b.q, equal_nan=True)
    assert np.array_equal(a.v, b.v, equal_nan=True)
    assert np.array_equal(a.newton_iterations, b.newton_iterations)
    assert np.array_equal(a.final_aero_state, b.final_aero_state, equal_nan=True)
    assert a.completed == b.completed and a.message == b.message
    assert a.dt == b.dt


@pytest.fixture(scope="module")
def rom(default_model):
    return default_model.system("rom", rule=EXCLUDING)


@pytest.fixture(scope="module")
def rom_linear(default_model):
    return default_model.system("rom", rule=EXCLUDING, nonlinear=False)


@pytest.fixture
def ctrl_c():
    """SIGINT raises KeyboardInterrupt during the test, also when the test run inherited
    it ignored (a job started in the background by a non-interactive shell)."""
    import signal
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _mixed_cases(system):
    n = system.n_modes
    p = np.zeros(n)
    p[:3] = 2e-5  # about 0.2 h at the tip
    q = np.zeros(n)
    q[1] = -3e-5
    prev = system.march(22.0, 1.0, 0.05, perturbation=p)
    ones = np.ones(system.lattice.n_wing)
    return [
        BatchCase(18.0, 1.0, 0.15),
        BatchCase(24.0, 0.5, 0.10, perturbation=p),
        BatchCase(30.0, 2.0, 0.12, perturbation=q, gust_normalwash=_gust(system, 30.0, 0.12)),
        BatchCase(36.0, 1.0, 0.08, perturbation=p),  # beyond the 34 m/s flutter onset
        BatchCase(22.0, 1.0, 0.07, state=prev.final_state),  # continues a previous run
        BatchCase(27.0, 0.0, 0.09, gust_normalwash=lambda k: 5e-4 * np.cos(0.2 * k) * ones),
    ]


def test_batch_is_bit_identical_to_single_marches(rom, rom_linear):
    # Mixed speeds (different StepOperators and step counts), incidences, gusts (array and
    # callable), perturbations and a restart state, nonlinear and linear cases in one batch.
    cases = _mixed_cases(rom)
    systems = [rom] * len(cases) + [rom_linear] * 3
    cases = cases + cases[1:4]
    runs = march_batch(systems, cases)
    assert runs.completed.all()
    assert len(set(runs.n_steps.tolist())) > 3  # padded: the cases have different lengths
    for i, (sy, c) in enumerate(zip(systems, cases)):
        _assert_identical(runs.result(i), _single(sy, c))
    # the schedule does not enter the arithmetic: one worker gives the same bits
    again = march_batch(systems, cases, workers=1)
    assert np.array_equal(again.q, runs.q, equal_nan=True)
    # the tip-only history: same final states bit for bit; the tip is the same dot product
    # summed in another order (round-off of a 10-term sum, a few ulps of the largest term)
    tip = march_batch(systems, cases, history="tip")
    assert tip.q is None
    assert np.array_equal(tip.final_q, runs.final_q)
    assert np.array_equal(tip.final_aero, runs.final_aero)
    w = runs.tip_deflection
    scale = np.nanmax(np.abs(w), axis=1, keepdims=True)
    assert np.array_equal(np.isnan(tip.tip_deflection), np.isnan(w))
    ok = ~np.isnan(w)
    assert np.all(np.abs(tip.tip_deflection - w)[ok] <= (1e-13 * scale * np.ones_like(w))[ok])


def test_failed_cases_keep_their_partial_history_and_do_not_stop_the_others(rom, rom_linear,
                                                                            tmp_path):
    # A linear case beyond flutter runs away (test_aeroelastic.py::test_runaway_...), a
    # nonlinear case started 300 h away from equilibrium exceeds the Newton iterations at its
    # first step; both stop alone with what they computed, exactly as their single runs do.
    n = rom.n_modes
    small, runaway, huge = np.zeros(n), np.zeros(n), np.zeros(n)
    small[:3] = 2e-5
    runaway[1] = 1e-3
    huge[0] = 0.1
    systems = [rom, rom_linear, rom, rom, rom_linear]
    cases = [BatchCase(20.0, 0.0, 0.1, perturbation=small),
             BatchCase(40.0, 0.0, 3.0, perturbation=runaway),
             BatchCase(20.0, 0.0, 0.05, perturbation=huge),
             BatchCase(25.0, 0.5, 0.1, perturbation=small),
             BatchCase(30.0, 0.0, 0.1, perturbation=small)]
    kw = {"runaway_over_thickness": 5.0}
    runs = march_batch(systems, cases, **kw)
    assert runs.messages == ("completed", "runaway", "Newton failed", "completed", "completed")
    for i, (sy, c) in enumerate(zip(systems, cases)):
        _assert_identical(runs.result(i), _single(sy, c, **kw))
    assert runs.steps_done[2] == 0 and runs.steps_done[1] < runs.n_steps[1]
    assert abs(runs.tip_deflection[1, runs.steps_done[1]]) > 5.0 * rom.structure.thickness
    assert np.all(np.isnan(runs.q[1, runs.steps_done[1] + 1:]))  # padded, not stale
    for i, kind in ((1, DivergenceError), (2, ConvergenceError)):
        with pytest.raises(kind) as single:
            sy, c = systems[i], cases[i]
            sy.march(c.speed, c.alpha0_deg, c.duration, perturbation=c.perturbation, **kw)
        assert isinstance(runs.error(i), kind) and str(runs.error(i)) == str(single.value)
    assert runs.error(0) is None
    d = runs.to_dict()
    assert [x["message"] for x in d["cases"]] == list(runs.messages)
    # the JSON says what failed and where, as the exception march raises
    assert [x["error"] for x in d["cases"]] == [
        None if e is None else str(e) for e in map(runs.error, range(runs.n_cases))]
    assert "did not converge" in d["cases"][2]["error"]
    ds = runs.to_xarray()
    assert ds.status.values.tolist() == [0, 3, 1, 0, 0]
    assert np.array_equal(ds.tip_deflection.values, runs.tip_deflection, equal_nan=True)
    # a real NetCDF file (the engine aeroplate's CLI writes), reopened: same values and units
    import xarray as xr
    path = tmp_path / "batch.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        assert back.status.values.tolist() == [0, 3, 1, 0, 0]
        # CF flags: each code a result can hold with its meaning, and no other (not 4,
        # 'interrupted': an interrupted batch returns nothing)
        meaning = dict(zip(back.status.attrs["flag_values"].tolist(),
                           back.status.attrs["flag_meanings"].split()))
        assert meaning == {0: "completed", 1: "Newton_failed", 2: "non-finite_state",
                           3: "runaway", 5: "no_static_equilibrium"}
        assert np.array_equal(back.n_steps.values, runs.n_steps)
        assert np.array_equal(back.steps_done.values, runs.steps_done)
        assert np.array_equal(back.tip_deflection.values, runs.tip_deflection, equal_nan=True)
        assert back.tip_deflection.attrs["units"] == "m" and back.speed.attrs["units"] == "m/s"


def test_the_start_state_is_the_steady_equilibrium_of_the_lattice(default_model):
    # The state every march starts from (start_state, for the single and the batched march)
    # checked against the lattice's own steady equation, not against the march that uses
    # it: at rest at the static equilibrium the vortices solve (A + B) Gamma = T w_eq with
    # w_eq = W_x q_eq + w_alpha (docs/model.md section 3.2; the full order's state is
    # Gamma), the modal state is the equilibrium plus the perturbation, and v = 0.
    # Round-off of the steady solve: 1e-10 of T w_eq.
    from aeroplate.conventions import incidence_normalwash
    full = default_model.system("full")
    pert = np.zeros(full.n_modes)
    pert[:3] = 2e-5
    eq, q, v, a = start_state(full, 25.0, 1.0, 10, perturbation=pert)
    lat = full.lattice
    w_eq = full.coupling.collocation_slope @ eq.q + incidence_normalwash(1.0, lat.n_wing)
    rhs = lat.T @ w_eq
    np.testing.assert_allclose((lat.A + lat.B) @ a, rhs, rtol=0, atol=1e-10 * np.abs(rhs).max())
    assert np.array_equal(q, eq.q + pert) and not v.any()
    assert eq.relative_residual < 1e-10


def test_structured_full_order_step_equals_the_dense_one(default_model):
    # docs/model.md section 5: the dense propagator is Q T Q^T from the real Schur form of
    # -A^-1 B, equal to the lattice's own step A Gamma' + B Gamma = T w' to the Schur
    # round-off (~1e-13 relative per step, measured 1e-14 on q over 98 steps).  The modal
    # history, a few thousand steps' worth of stable response, is held to 1e-9.
    full = default_model.system("full")
    n = full.n_modes
    pert = np.zeros(n)
    pert[:2] = 1e-4
    eq = full.static(25.0, 1.0)
    cases = [BatchCase(25.0, 1.0, 0.06, initial=eq, perturbation=pert),
             BatchCase(30.0, 0.5, 0.05, gust_normalwash=_gust(full, 30.0, 0.05))]
    fast = march_batch(full, cases)
    assert fast.aero_step == "structured"
    dense = march_batch(full, cases, aero_step="dense")
    for i, c in enumerate(cases):
        ref = _single(full, c)
        _assert_identical(fast.result(i), ref)  # march() takes the structured step too
        s = dense.result(i)  # the dense propagator Q T Q^T: equal to round-off
        scale_q, scale_v = np.abs(ref.q).max(), np.abs(ref.v).max()
        np.testing.assert_allclose(s.q, ref.q, rtol=1e-9, atol=1e-9 * scale_q)
        np.testing.assert_allclose(s.v, ref.v, rtol=1e-9, atol=1e-9 * scale_v)
        np.testing.assert_allclose(s.final_aero_state, ref.final_aero_state, rtol=1e-9,
                                   atol=1e-9 * np.abs(ref.final_aero_state).max())
    # the single-case entry for march.py runs the same loop as the batch, bit for bit
    c = cases[1]
    steps = int(round(c.duration / full.blocks(c.speed).dt))
    eq1, q, v, a = start_state(full, c.speed, c.alpha0_deg, steps, wg=c.gust_normalwash)
    Q, V, iters, status, k, a_end = compiled_march(
        full, c.speed, c.alpha0_deg, q, v, a, steps, c.gust_normalwash, 1e-10, 25,
        full.tip_shape, 1e3 * full.structure.thickness)
    assert status == 0 and k == steps
    assert np.array_equal(Q, fast.result(1).q) and np.array_equal(a_end, fast.final_aero[1])


def test_the_compiled_march_equals_the_numpy_oracle_in_a_gust(rom):
    # march() runs the package's one compiled step (kernel._march_case, a batch of one),
    # whose products are reorganized for speed (BLAS products into buffers, the von Karman
    # force and Jacobian gathering their monomials); the numpy oracle is written from the
    # equations (march.numpy_oracle_march).  A gust case past the mode-8 onset (12.76 m/s
    # with this rule; below the 34 m/s modes 1-3 onset): measured 0.6-4e-14 of the largest
    # coordinate apart after 61-142 steps, with the same Newton iteration counts; 1e-12
    # bounds that with margin, and a wrong term or sign of the algorithm would be 1e-3.
    c = _mixed_cases(rom)[2]
    kw = dict(perturbation=c.perturbation, gust_normalwash=c.gust_normalwash)
    run = rom.march(c.speed, c.alpha0_deg, c.duration, **kw)
    ref = rom.march(c.speed, c.alpha0_deg, c.duration, compiled=False, **kw)
    assert run.completed and ref.completed and run.q.shape == ref.q.shape
    np.testing.assert_allclose(run.q, ref.q, rtol=0, atol=1e-12 * np.abs(ref.q).max())
    # v' = 2 (q' - q) / dt - v amplifies round-off (an explicit inverse against LU)
    np.testing.assert_allclose(run.v, ref.v, rtol=0, atol=1e-10 * np.abs(ref.v).max())
    np.testing.assert_allclose(run.final_aero_state, ref.final_aero_state, rtol=0,
                               atol=1e-12 * np.abs(ref.final_aero_state).max())
    assert np.array_equal(run.newton_iterations, ref.newton_iterations)


def test_bad_input_is_refused_before_any_work(default_model, rom, monkeypatch):
    from aeroplate.aeroelastic import kernel

    def no_march(*args, **kwargs):
        raise AssertionError("the kernel ran before the input was checked")

    monkeypatch.setattr(kernel, "march_batch_kernel", no_march)
    with pytest.raises(CaseError, match="unknown batch case field"):
        march_batch(rom, [{"speed": 20.0, "alpha0_deg": 1.0, "duraton": 0.1}])
    with pytest.raises(CaseError, match="history must be one of"):
        march_batch(rom, [BatchCase(20.0, 1.0, 0.1)], history="all")
    with pytest.raises(CaseError, match="not the same coupled system"):
        march_batch([rom, default_model.system("rom")], [BatchCase(20.0, 1.0, 0.1)] * 2)
    with pytest.raises(CaseError, match="needs the full-order lattice"):
        march_batch(rom, [BatchCase(20.0, 1.0, 0.1)], aero_step="structured")
    with pytest.raises(CaseError, match="at least one case"):
        march_batch(rom, [])
    with pytest.raises(CaseError, match="perturbation must have shape"):
        march_batch(rom, [BatchCase(20.0, 1.0, 0.1, perturbation=np.zeros(3))])
    with pytest.raises(CaseError, match="speed"):
        march_batch(rom, [BatchCase(-1.0, 1.0, 0.1)])
    # in a batch of many cases each refusal names the case and field, the value received
    # and what was expected (validation.py's bounds), before any static solve or march
    good = BatchCase(20.0, 1.0, 0.05)
    n, nw = rom.n_modes, rom.lattice.n_wing
    steps = int(round(0.05 / rom.blocks(20.0).dt))
    gust = np.zeros((steps + 1, nw))
    gust[7, 3] = np.nan
    refused = [
        (BatchCase(np.nan, 1.0, 0.05), r"cases\[1\]\.speed must be a finite airspeed .*got nan"),
        (BatchCase(20.0, np.nan, 0.05), r"cases\[1\]\.alpha0_deg must be .*got nan"),
        (BatchCase(20.0, 1.0, -0.1), r"cases\[1\]\.duration must be a finite positive "
                                     r"duration in s; got -0\.1"),
        (BatchCase(20.0, 1.0, np.inf), r"cases\[1\]\.duration .*got inf"),
        # 7.9e11 steps: 126 TB of padded history, beyond any machine's memory
        (BatchCase(20.0, 1.0, 1e9), r"need .* GiB, more than this machine's .*cases\[1\] "
                                    r"\(787401574803 steps\); history='tip'"),
        (BatchCase(20.0, 1.0, 0.05, perturbation=np.full(n, np.nan)),
         r"cases\[1\]\.perturbation must be finite; got nan at index 0"),
        (BatchCase(20.0, 1.0, 0.05, perturbation="small"),
         r"cases\[1\]\.perturbation must be a finite array of shape \(10,\); got str"),
        (BatchCase(20.0, 1.0, 0.05, gust_normalwash=gust),
         r"cases\[1\]\.gust_normalwash must be finite; got nan at step 7, collocation point 3"),
        (BatchCase(20.0, 1.0, 0.05, initial="eq"), r"cases\[1\]\.initial must be a static"),
        ({"speed": 20.0}, r"cases\[1\] lacks the field\(s\) 'alpha0_deg', 'duration'"),
        (None, r"cases\[1\] must be a BatchCase or a mapping .*got NoneType"),
    ]
    for bad, message in refused:
        with pytest.raises(CaseError, match=message):
            march_batch(rom, [good, bad])
    for kw, message in (({"tol": np.nan}, r"tol must be .*got nan"),
                        ({"max_iter": 0}, r"max_iter must be .*>= 1; got 0"),
                        ({"runaway_over_thickness": -1.0}, r"runaway_over_thickness .*got -1"),
                        ({"workers": 0}, r"workers must be .*got 0")):
        with pytest.raises(CaseError, match=message):
            march_batch(rom, [good], **kw)
    with pytest.raises(CaseError, match=r"sequence of BatchCase .*got BatchCase \(put a single"):
        march_batch(rom, good)
    with pytest.raises(CaseError, match=r"systems must be one CoupledSystem or a sequence .*str"):
        march_batch("rom", [good])
    monkeypatch.undo()
    runs = march_batch(rom, [BatchCase(20.0, 1.0, 0.02)], history="tip")
    with pytest.raises(CaseError, match="history='tip'"):
        runs.result(0)


def test_a_later_cases_bad_gust_is_refused_before_any_static_solve(rom, monkeypatch):
    # batched-march.md: every case is checked before any static solve.  The gust (an
    # array's shape, a callable's return) was checked only when the loop reached its case,
    # after the static solves and step operators of every case before it.
    from aeroplate.aeroelastic import statics

    def no_static(*args, **kwargs):
        raise AssertionError("a static solve ran before the gusts were checked")

    monkeypatch.setattr(statics, "static_equilibrium", no_static)
    monkeypatch.setattr(batch_module, "step_operators", no_static)
    nw = rom.lattice.n_wing
    steps = count_steps(0.05, rom.lattice.time_step(20.0))
    good = [BatchCase(20.0 + i, 1.0, 0.05) for i in range(3)]
    for bad, got in ((np.zeros((3, nw)), r"\(3, 120\)"), (lambda k: np.zeros(3), r"\(40, 3\)")):
        with pytest.raises(CaseError, match=rf"cases\[3\]\.gust_normalwash must have shape "
                                            rf"\({steps + 1}, {nw}\); got {got}"):
            march_batch(rom, good + [BatchCase(20.0, 1.0, 0.05, gust_normalwash=bad)])


def test_the_memory_refusal_counts_each_cases_step_operators(rom, monkeypatch):
    # Each case holds its stacked step operators (46 kB for this ROM) whatever its length:
    # a study of very many short cases outgrew the memory in them while the refusal counted
    # only the histories and gusts.  On a machine of 4 MB, 200 one-step cases (9 MB of
    # operators, 66 kB of histories) are refused, 20 are marched.
    monkeypatch.setattr(batch_module, "_physical_memory", lambda: 4 * 2**20)
    one = BatchCase(20.0, 1.0, rom.lattice.time_step(20.0))
    with pytest.raises(CaseError, match=r"need 0\.00[89]\d* GiB, more than this machine's "
                                        r"0\.00391 GiB: 200 case\(s\) of 46\.8 kB"):
        march_batch(rom, [one] * 200)
    assert march_batch(rom, [one] * 20).completed.all()


def test_a_gust_callables_own_error_names_its_case(rom):
    # A callable gust that indexes a table too short for its case raises IndexError, which
    # named neither the case nor the step in a batch of many; it now carries a note saying
    # both (its type and text unchanged).
    steps = count_steps(0.05, rom.lattice.time_step(20.0))
    table = np.zeros((steps, rom.lattice.n_wing))  # one row short
    cases = [BatchCase(20.0, 1.0, 0.05),
             BatchCase(20.0, 1.0, 0.05, gust_normalwash=table.__getitem__)]
    with pytest.raises(IndexError) as err:
        march_batch(rom, cases)
    assert err.value.__notes__ == [f"raised by cases[1].gust_normalwash at step index {steps} "
                                   f"of 0-{steps}"]


def test_complex_inputs_are_refused_not_cast_to_their_real_part(rom):
    # numpy casts a complex array to float dropping the imaginary part with only a
    # ComplexWarning: a perturbation or gust left complex (a phasor without .real) was
    # marched as its real part.  It is refused, naming the field; a gust of zero imaginary
    # part is the real array, exactly.
    n, nw = rom.n_modes, rom.lattice.n_wing
    steps = count_steps(0.02, rom.lattice.time_step(20.0))
    p = np.zeros(n) + 1e-6
    g = np.full((steps + 1, nw), 1e-4)
    for field, value in (("perturbation", p + 1e-7j), ("gust_normalwash", g * (1 + 1j))):
        with pytest.raises(CaseError, match=rf"cases\[0\]\.{field} must be real; got complex"):
            march_batch(rom, [BatchCase(20.0, 1.0, 0.02, **{field: value})])
    real = march_batch(rom, [BatchCase(20.0, 1.0, 0.02, perturbation=p, gust_normalwash=g)])
    zero = march_batch(rom, [BatchCase(20.0, 1.0, 0.02, perturbation=p,
                                       gust_normalwash=g + 0j)])
    assert np.array_equal(real.q, zero.q)


def test_the_single_march_refuses_complex_starts_as_the_batch_does(rom):
    # A BatchCase holds what system.march takes, and the batch refuses a complex
    # perturbation or state; system.march had cast them to their real part with only
    # numpy's ComplexWarning.  A zero imaginary part is the real array, exactly.
    import warnings
    start = rom.march(20.0, 1.0, 0.01).final_state
    p = np.zeros(rom.n_modes) + 1e-6
    with pytest.raises(CaseError, match=r"^perturbation must be real; got complex"):
        rom.march(20.0, 1.0, 0.02, perturbation=p + 1e-7j)
    for field in ("q", "v", "aero"):
        bad = dataclasses.replace(start, **{field: getattr(start, field) + 1e-7j})
        with pytest.raises(CaseError, match=rf"^state\.{field} must be real; got complex"):
            rom.march(20.0, 1.0, 0.02, state=bad)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning either
        zero = rom.march(20.0, 1.0, 0.02, perturbation=p + 0j)
    assert np.array_equal(zero.q, rom.march(20.0, 1.0, 0.02, perturbation=p).q)


def test_a_case_without_static_equilibrium_stops_alone(rom_linear):
    # 70 m/s is beyond the linear static divergence of the default plate (statics.py refuses
    # an equilibrium whose aeroelastic stiffness lost definiteness): that case is not
    # marched (status 5, its error naming it and carrying the static solve's reason), and
    # the others are marched exactly as on their own.  It had stopped the whole batch.
    cases = [BatchCase(20.0, 1.0, 0.05), BatchCase(70.0, 1.0, 0.05), BatchCase(25.0, 0.0, 0.05)]
    with pytest.raises(ConvergenceError) as alone:
        rom_linear.static(70.0, 1.0)
    runs = march_batch(rom_linear, cases)
    assert runs.status.tolist() == [0, 5, 0]
    assert runs.messages[1] == "no static equilibrium" and runs.steps_done[1] == 0
    assert runs.n_steps[1] == count_steps(0.05, rom_linear.lattice.time_step(70.0)) > 0
    err = runs.error(1)
    assert isinstance(err, ConvergenceError)
    assert str(err).startswith("cases[1] (U = 70 m/s, alpha0 = 1 deg) was not marched: no "
                               "static equilibrium") and str(alone.value) in str(err)
    with pytest.raises(ConvergenceError, match=r"cases\[1\]"):
        runs.result(1)
    assert np.isnan(runs.tip_deflection[1]).all() and np.isnan(runs.final_q[1]).all()
    for i in (0, 2):
        one = rom_linear.march(cases[i].speed, cases[i].alpha0_deg, cases[i].duration)
        np.testing.assert_array_equal(runs.result(i).q, one.q)
    d = runs.to_dict()["cases"][1]
    assert d["completed"] is False and d["error"] == str(err)
    assert d["final_tip_deflection_m"] is None
    json.dumps(runs.to_dict(), allow_nan=False)


def test_a_stepping_without_static_equilibrium_stops_alone_in_a_batch(rom):
    # frequency_responses: "a chain whose run fails stops there; the others go on".  Its
    # batched form took result(k) of every case, which raises for one not marched (status
    # 5): a chain at 60 m/s, beyond static divergence, raised out of the whole study,
    # where the chains run alone stop it with the static solve's reason.
    from aeroplate.analyses.response import frequency_responses
    conditions = [(20.0, 1.0, "up"), (60.0, 0.0, "up")]
    kw = {"frequencies": [5.0, 10.0], "duration": 0.1}
    batched = frequency_responses(rom, conditions, **kw)
    alone = frequency_responses(rom, conditions, batched=False, **kw)
    assert batched[1].stopped.startswith("stopped at 5 Hz: the equilibrium at U = 60.0 m/s")
    for b, a in zip(batched, alone):
        assert b.stopped == a.stopped
        assert np.array_equal(b.rms_deflection_over_thickness, a.rms_deflection_over_thickness,
                              equal_nan=True)
    assert np.isfinite(batched[0].rms_deflection_over_thickness).all()


def test_simulate_batch_counts_each_runs_operators_in_its_chunks(rom, monkeypatch):
    # A chunk of max_case_steps case-steps of very short runs had held any number of runs,
    # each with its step operators (about 47 kB, 40 case-steps' worth): 100 000 case-steps
    # of 3-step runs were 33 000 runs, 1.5 GB of operators in one batched march.
    from aeroplate.analyses import simulation
    sizes = []
    monkeypatch.setattr(simulation, "_march_chunk", lambda system, runs, chunk, *a: sizes.append(
        len(chunk)))
    runs = [(20.0, 1.0, None, 0.0038)] * 25  # 3 steps of 1.27 ms
    simulation.simulate_batch(rom, runs, max_case_steps=4 * simulation.OPERATOR_CASE_STEPS)
    assert sizes == [4] * 6 + [1]


def test_a_run_too_short_for_statistics_fails_alone_in_simulate_batch(rom):
    # simulate_batch returns per run the error simulate raises for it, and a failing run
    # does not stop the others.  A run of 2 steps (3 samples, too few for the tip
    # statistics) raised out of the whole batch from its statistics, losing every run.
    from aeroplate.analyses.simulation import simulate, simulate_batch
    runs = [(20.0, 1.0, None, 0.05), (20.0, 1.0, None, 0.003)]
    out = simulate_batch(rom, runs)
    with pytest.raises(CaseError) as alone:
        simulate(rom, *runs[1][:2], duration=runs[1][3])
    assert isinstance(out[1], CaseError) and str(out[1]) == str(alone.value)
    assert np.array_equal(out[0].q, simulate(rom, 20.0, 1.0, duration=0.05).q)


@pytest.mark.parametrize("batched", [True, False])
def test_a_stepping_too_short_for_statistics_stops_its_chain_not_the_study(rom, batched):
    # 3 ms is 2 steps of 1.27 ms at 20 m/s, too few samples for the tip statistics, and 3
    # steps of 1.02 ms at 25 m/s, enough: the first had raised out of the whole study,
    # batched or not; the docstring promises that a chain whose run fails stops there.
    from aeroplate.analyses.response import frequency_responses
    short, other = frequency_responses(rom, [(20.0, 1.0, "up"), (25.0, 1.0, "up")],
                                       [5.0, 6.0], duration=0.003, first_duration=0.003,
                                       batched=batched)
    assert short.stopped.startswith("stopped at 5 Hz: ") and "samples" in short.stopped
    assert np.isnan(short.rms_deflection_over_thickness).all()
    assert other.stopped == "" and np.isfinite(other.rms_deflection_over_thickness).all()


def test_a_perturbation_given_with_a_state_is_refused(rom):
    # The run starts from the state, and the perturbation had been dropped without a word,
    # in march and in the batch alike.
    start = rom.march(20.0, 1.0, 0.01).final_state
    pert = np.full(rom.n_modes, 1e-4)
    with pytest.raises(CaseError, match=r"^perturbation applies to a start from the static "
                                        r"equilibrium; with state the run starts"):
        rom.march(20.0, 1.0, 0.01, state=start, perturbation=pert)
    cases = [BatchCase(20.0, 1.0, 0.01, state=start),
             BatchCase(20.0, 1.0, 0.01, state=start, perturbation=pert)]
    with pytest.raises(CaseError, match=r"^cases\[1\]\.perturbation applies .* with "
                                        r"cases\[1\]\.state the run starts"):
        march_batch(rom, cases)


def test_frequency_responses_refuses_no_or_malformed_conditions(rom):
    # No conditions raised IndexError from the progress label, a pair without its direction
    # a bare "not enough values to unpack": both are CaseErrors saying what is expected.
    from aeroplate.analyses.response import frequency_responses
    with pytest.raises(CaseError, match=r"conditions must hold at least one .*got none"):
        frequency_responses(rom, [], [5.0], duration=0.1)
    with pytest.raises(CaseError, match=r"conditions\[1\] must be \(U m/s, alpha0 deg, 'up' or "
                                        r"'down'\); got \(20\.0, 1\.0\)"):
        frequency_responses(rom, [(20.0, 1.0, "up"), (20.0, 1.0)], [5.0], duration=0.1)
    # a NaN incidence was marched: its chain stopped at the first frequency instead
    with pytest.raises(CaseError, match=r"conditions\[1\] alpha0_deg must be .*got nan"):
        frequency_responses(rom, [(20.0, 1.0, "up"), (20.0, np.nan, "up")], [5.0],
                            duration=0.1)


def test_frequency_response_refuses_under_its_own_argument_names(rom):
    # frequency_response delegates to frequency_responses with one condition: its bad speed
    # had been refused as "conditions[0] U", a name it does not take (before that check it
    # had said "speed"); frequency_responses names the condition of a bad direction too.
    from aeroplate.analyses.response import frequency_response, frequency_responses
    for speed, alpha, match in ((np.nan, 1.0, r"^speed must be .*got nan"),
                                (20.0, 11.0, r"^alpha0_deg must be .*got 11")):
        with pytest.raises(CaseError, match=match):
            frequency_response(rom, speed, alpha, [5.0], duration=0.1)
    with pytest.raises(CaseError, match=r"^direction must be 'up' or 'down'; got 'left'"):
        frequency_response(rom, 20.0, 1.0, [5.0], "left", duration=0.1)
    with pytest.raises(CaseError, match=r"^conditions\[1\] direction must be 'up' or 'down'"):
        frequency_responses(rom, [(20.0, 1.0, "up"), (20.0, 1.0, "left")], [5.0],
                            duration=0.1)


def test_simulate_batch_refuses_each_bad_run_as_simulate_does(rom):
    # simulate_batch converted every run with float() first: a speed given as the string
    # '20' or an incidence True was marched (simulate refuses both), a None raised a bare
    # TypeError out of the whole batch, and a run without its duration a bare ValueError.
    from aeroplate.analyses.simulation import simulate, simulate_batch
    runs = [("20", 1.0, None, 0.05), (20.0, True, None, 0.05), (None, 1.0, None, 0.05),
            (20.0, 1.0, None, 0.05)]
    out = simulate_batch(rom, runs)
    for run, got in zip(runs[:3], out):
        with pytest.raises(CaseError) as alone:
            simulate(rom, *run[:3], duration=run[3])
        assert isinstance(got, CaseError) and str(got) == str(alone.value)
    assert np.array_equal(out[3].q, simulate(rom, 20.0, 1.0, duration=0.05).q)
    with pytest.raises(CaseError, match=r"runs\[1\] must be \(speed m/s, alpha0 deg, gust or "
                                        r"None, duration s\); got \(20\.0, 1\.0, None\)"):
        simulate_batch(rom, [runs[3], (20.0, 1.0, None)])


def test_a_run_without_a_numeric_duration_fails_alone_also_with_a_transient(rom):
    # With transient_s, the transient check formatted each run's duration with :g before
    # any check of it: a None or '0.05' raised a bare TypeError or ValueError out of the
    # whole batch (and out of simulate), where the run alone should fail with its CaseError.
    from aeroplate.analyses.simulation import simulate, simulate_batch
    runs = [(20.0, 1.0, None, None), (20.0, 1.0, None, "0.05"), (20.0, 1.0, None, 0.05)]
    out = simulate_batch(rom, runs, transient_s=0.01)
    for run, got in zip(runs[:2], out):
        with pytest.raises(CaseError, match=r"^duration must be a finite time in s") as alone:
            simulate(rom, *run[:3], duration=run[3], transient_s=0.01)
        assert isinstance(got, CaseError) and str(got) == str(alone.value)
    assert np.array_equal(out[2].q, simulate(rom, 20.0, 1.0, duration=0.05,
                                             transient_s=0.01).q)


def test_a_non_finite_case_has_valid_json(rom_linear):
    # A gust normal-wash of 1e308 (finite, so accepted) from step 2 overflows the linear
    # state to non-finite numbers at step 2 (status 2), as the single run says.  Its JSON
    # form had NaN as the final and largest tip deflection, which json refuses; it gives
    # None and the largest of the finite steps before.
    nw = rom_linear.lattice.n_wing
    k = count_steps(0.01, rom_linear.lattice.time_step(20.0))
    g = np.zeros((k + 1, nw))
    g[2:] = 1e308
    kw = {"runaway_over_thickness": 1e12}
    c = BatchCase(20.0, 1.0, 0.01, gust_normalwash=g)
    with pytest.raises(DivergenceError, match="non-finite state at step 2") as single:
        rom_linear.march(c.speed, c.alpha0_deg, c.duration, gust_normalwash=g, **kw)
    for history in ("full", "tip"):
        runs = march_batch(rom_linear, [c], history=history, **kw)
        assert runs.messages == ("non-finite state",) and runs.steps_done[0] == 2
        d = json.loads(json.dumps(runs.to_dict(), allow_nan=False))["cases"][0]
        assert d["error"] == str(single.value)
        assert d["final_tip_deflection_m"] is None
        w = single.value.partial.tip_deflection
        assert not np.isfinite(w[-1]) and not np.isfinite(runs.tip_deflection[0, 2])
        assert d["max_abs_tip_deflection_m"] == np.max(np.abs(runs.tip_deflection[0, :2]))
        # the tip sum's order differs from the single run's (1e-13, as above)
        assert d["max_abs_tip_deflection_m"] == pytest.approx(np.max(np.abs(w[:-1])), rel=1e-13)


def _filled(row) -> int:
    """How many leading entries of a history row are finite (the steps written so far plus
    the start), found by bisection: a few reads, while the march may still be running."""
    lo, hi = 0, row.shape[0]  # row[:lo + 1] finite; row[hi:] not yet written
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if np.isfinite(row[mid]):
            lo = mid
        else:
            hi = mid
    return lo + 1


def _count_steps_at_the_flag(monkeypatch, rows):
    """Patch the compiled call so that a Ctrl-C comes 0.5 s after it starts (only a
    trigger: nothing is timed), and so that, right after Ctrl-C sets the abort flag, the
    steps written so far are counted (``rows(out)``: the history rows of the call's
    Outputs); returns {"at_flag": counts, "out": the Outputs} once the call has raised."""
    import os
    import signal
    import threading

    from aeroplate.aeroelastic import interruptible as module
    seen = {}
    real_call, real_wait = module.interruptible, module._wait_for_the_helper

    def call(abort, kernel, *args, **kw):
        seen["out"] = args[-2]  # (..., cases, shared, out, abort)
        timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        try:
            return real_call(abort, kernel, *args, **kw)
        finally:
            timer.join()

    def wait():
        seen["at_flag"] = [_filled(r) for r in rows(seen["out"])]
        return real_wait()

    monkeypatch.setattr(module, "interruptible", call)
    monkeypatch.setattr(batch_module, "_interruptible", call)
    monkeypatch.setattr(module, "_wait_for_the_helper", wait)
    return seen


def test_ctrl_c_stops_a_long_batch_at_once(rom, ctrl_c, monkeypatch):
    # A compiled call returns to the interpreter only at its end, so a Ctrl-C would wait for
    # the whole batch (here two cases of 1500 s, 1.2-1.3 x 10^6 steps each).  The interrupt,
    # sent 0.5 s into the march (only a trigger: nothing is timed), must stop it at once:
    # counted in steps, each case makes at most one step after the flag is set (the worker
    # reads the flag before every step), and no march is left running.  Each case is far
    # longer than that, so a flag read only when a case starts (a load hoisted out of the
    # step loop) fails here, on any machine and under any load.

    cases = _long_cases(rom, 1500.0)
    march_batch(rom, [BatchCase(20.0, 1.0, 0.01)])  # compiled
    seen = _count_steps_at_the_flag(monkeypatch, lambda out: list(out.TW))
    with pytest.raises(KeyboardInterrupt):
        march_batch(rom, cases, history="tip")
    monkeypatch.undo()
    at_flag = seen["at_flag"]
    after = [_filled(r) for r in seen["out"].TW]
    steps = [int(round(c.duration / rom.blocks(c.speed).dt)) for c in cases]
    assert max(at_flag) > 1 and all(a < n for a, n in zip(after, steps)), (at_flag, after)
    assert all(0 <= b - a <= 1 for a, b in zip(at_flag, after)), (at_flag, after)
    # no call still running: the kernel holds the turn (KERNEL_LOCK) until it returns
    assert not KERNEL_LOCK.locked()
    # the next batch is unaffected: bit-identical to the case run alone
    c = BatchCase(22.0, 1.0, 0.05, perturbation=cases[0].perturbation)
    _assert_identical(march_batch(rom, [c]).result(0), _single(rom, c))


def test_ctrl_c_stops_a_long_single_march_at_once(rom, ctrl_c, monkeypatch):
    # system.march runs the same compiled loop for one case; a march of 1500 s (1.2 x 10^6
    # steps) interrupted 0.5 s into it (a trigger, not a limit) makes at most one step
    # after the flag, as a batch does, and the next march is unaffected: bit-identical to
    # the same case in a batch.  A march shorter than IN_PLACE_STEPS runs in place (at most
    # about 0.1 s).

    from aeroplate.aeroelastic.operators import IN_PLACE_STEPS

    c = _long_cases(rom, 1500.0)[0]
    steps = count_steps(c.duration, rom.lattice.time_step(c.speed))
    assert steps > 50 * IN_PLACE_STEPS
    seen = _count_steps_at_the_flag(monkeypatch, lambda out: [out.Q[0, :, 0]])
    with pytest.raises(KeyboardInterrupt):
        _single(rom, c)
    monkeypatch.undo()
    (at_flag,), after = seen["at_flag"], _filled(seen["out"].Q[0, :, 0])
    assert 1 < at_flag <= after <= at_flag + 1 and after < steps + 1, (at_flag, after)
    # a march past the in-place limit, then one below it, each against the batch
    for duration in (IN_PLACE_STEPS * 1.2 * rom.lattice.time_step(22.0), 0.05):
        short = BatchCase(22.0, 1.0, duration, perturbation=c.perturbation)
        _assert_identical(march_batch(rom, [short]).result(0), _single(rom, short))


@pytest.mark.slow
def test_ctrl_c_during_the_first_compilation_stops_at_once(tmp_path):
    # With an empty numba cache (a first run, or the first after a source change) the long
    # march's kernel is compiled at its first call, for several seconds; compiled on the
    # helper thread, a Ctrl-C waited for the whole compilation (12.9 s measured).  It is
    # compiled in the calling thread first, where the signal stops it: a fresh process
    # with its own empty cache directory, Ctrl-C 1 s into the march, must raise within
    # 1.5 s of the signal.
    import os
    import subprocess
    import sys

    script = (
        "import os, signal, sys, threading, time\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "import aeroplate\n"
        "rom = aeroplate.build(aeroplate.Case.default()).system('rom')\n"
        "rom.static(20.0, 1.0)\n"
        "threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()\n"
        "t0 = time.perf_counter()\n"
        "try:\n"
        "    rom.march(20.0, 1.0, 1500.0)\n"
        "    print('not interrupted')\n"
        "except KeyboardInterrupt:\n"
        "    print(f'stopped {time.perf_counter() - t0 - 1.0:.3f}')\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    word, late = out.stdout.split()
    assert word == "stopped" and float(late) < 1.5, out.stdout


def test_a_second_ctrl_c_does_not_leave_the_march_running(ctrl_c):
    # While _interruptible waits for the stopping call, a second Ctrl-C must not cut the
    # wait short: it had raised at once, with the helper thread (and the compiled call)
    # still running.  A stand-in call that takes 0.6 s to stop (time.sleep releases the GIL
    # as the nogil kernel does); Ctrl-C at 0.1 s and again at 0.3 s: the first
    # KeyboardInterrupt is raised once the call has returned, at 0.6 s.
    import os
    import signal
    import threading
    import time

    from aeroplate.aeroelastic.batch import _interruptible

    def slow_call():
        time.sleep(0.6)

    timers = [threading.Timer(t, os.kill, (os.getpid(), signal.SIGINT)) for t in (0.1, 0.3)]
    t0 = time.perf_counter()
    for t in timers:
        t.start()
    abort = np.zeros(1, dtype=np.int64)
    with pytest.raises(KeyboardInterrupt):
        _interruptible(abort, slow_call)
    elapsed = time.perf_counter() - t0
    for t in timers:
        t.join()
    assert abort[0] == 1
    # no call still running: the kernel holds the turn (KERNEL_LOCK) until it returns
    assert not KERNEL_LOCK.locked()
    assert elapsed >= 0.6


def _flag_reader(abort, seconds, log):
    """A stand-in compiled call: runs ``seconds`` unless ``abort[0]`` is set, then stops
    0.4 s later (as a march stops within its step; sleep releases the GIL as nogil does)."""
    import time
    log.append("started")
    end = time.monotonic() + seconds
    while time.monotonic() < end and abort[0] == 0:
        time.sleep(0.01)
    if abort[0]:
        time.sleep(0.4)
    log.append("returned")


def test_a_ctrl_c_just_after_the_call_is_queued_stops_it(monkeypatch):
    # The call was queued for the helper thread before the wait that takes the signal
    # began; a Ctrl-C in between (CPython runs a handler as a call returns) raised without
    # setting the abort flag, so the call ran on to its end (3 s here) and the next call
    # waited behind it.  Now the flag is set and the raise waits until the call has
    # stopped, or finds it not started (then it never runs).
    import time

    from aeroplate.aeroelastic import interruptible as module

    queue_job = module._in_helper_thread
    first = [True]

    def queue_then_ctrl_c(job):
        queue_job(job)
        if first[0]:
            first[0] = False
            raise KeyboardInterrupt

    monkeypatch.setattr(module, "_in_helper_thread", queue_then_ctrl_c)
    abort, log = np.zeros(1, dtype=np.int64), []
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        module.interruptible(abort, _flag_reader, abort, 3.0, log)
    assert abort[0] == 1
    assert log in ([], ["started", "returned"]), "raised with the call still running"
    nxt = []
    module.interruptible(np.zeros(1, dtype=np.int64), nxt.append, "ran")
    assert nxt == ["ran"] and time.monotonic() - t0 < 2.0, "the next call waited"


def test_an_exception_while_stopping_is_raised_once_the_call_has_stopped(ctrl_c):
    # A SystemExit from a user's signal handler, arriving while a Ctrl-C waits for the call
    # to stop, had been raised at once with the call still running; it is raised (it wins
    # over the KeyboardInterrupt) once the call has returned.
    import os
    import signal
    import threading

    from aeroplate.aeroelastic.interruptible import interruptible

    def leave(signum, frame):
        raise SystemExit(3)

    previous = signal.signal(signal.SIGUSR1, leave)
    timers = [threading.Timer(0.1, os.kill, (os.getpid(), signal.SIGINT)),
              threading.Timer(0.25, os.kill, (os.getpid(), signal.SIGUSR1))]
    abort, log = np.zeros(1, dtype=np.int64), []
    try:
        for t in timers:
            t.start()
        with pytest.raises(SystemExit):
            interruptible(abort, _flag_reader, abort, 3.0, log)
        assert log == ["started", "returned"], "raised with the call still running"
    finally:
        for t in timers:
            t.join()
        signal.signal(signal.SIGUSR1, previous)


def test_workers_are_at_most_the_callers_numba_threads(rom, monkeypatch):
    # numba.set_num_threads holds for the thread that calls it; the batch runs on the
    # helper thread, which kept numba's default: after set_num_threads(1), workers=2 still
    # ran two threads.  The batch now takes the caller's count as its limit.
    import numba

    from aeroplate.aeroelastic import batch

    seen = []

    def record(abort, kernel, n_workers, *args):
        seen.append(n_workers)
        return kernel(n_workers, *args)

    monkeypatch.setattr(batch, "_interruptible", record)
    cases = [BatchCase(20.0, 1.0, 0.01), BatchCase(22.0, 1.0, 0.01), BatchCase(24.0, 1.0, 0.01)]
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        runs = march_batch(rom, cases, workers=2)
    finally:
        numba.set_num_threads(before)
    march_batch(rom, cases, workers=8)
    assert seen == [1, min(before, 3)]
    for i, c in enumerate(cases):
        _assert_identical(runs.result(i), _single(rom, c))


def test_the_case_counter_takes_only_an_int64_array():
    # The counter's atomic add is 8 bytes wide: on an int32 array it wrote past the end
    # (and returned garbage), on a float64 one it corrupted the bits.  Refused in typing.
    import numba
    from numba.core.errors import TypingError

    from aeroplate.aeroelastic.kernel import _take_next

    @numba.njit
    def take(counter):
        return _take_next(counter)

    c = np.zeros(1, dtype=np.int64)
    assert [take(c), take(c), c[0]] == [0, 1, 2]
    for bad in (np.zeros(2, dtype=np.int32), np.zeros(1), np.zeros((1, 1), dtype=np.int64)):
        with pytest.raises(TypingError):
            take(bad)


def test_ctrl_c_while_another_threads_batch_has_the_turn_stops_at_once(ctrl_c):
    # Batches of several threads take turns (KERNEL_LOCK).  A Ctrl-C while this thread's
    # call waited for its turn had waited for the other thread's whole batch (minutes for
    # a large one); it is raised at once, the call not run.  The other batch: the lock
    # held for 3 s by a thread; Ctrl-C at 0.2 s.
    import os
    import signal
    import threading
    import time

    from aeroplate.aeroelastic import batch

    held, ran = threading.Event(), []

    def other_batch():
        with KERNEL_LOCK:
            held.set()
            time.sleep(3.0)

    other = threading.Thread(target=other_batch)
    other.start()
    assert held.wait(10)
    timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT))
    abort = np.zeros(1, dtype=np.int64)
    t0 = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            batch._interruptible(abort, lambda: ran.append("ran"))
        elapsed = time.perf_counter() - t0
    finally:
        timer.join()
        other.join()
    assert abort[0] == 1 and ran == []
    assert elapsed < 1.5, elapsed
    # no call still running: the kernel holds the turn (KERNEL_LOCK) until it returns
    assert not KERNEL_LOCK.locked()


def _exit_code_of_forked(check, alarm_s: int) -> int:
    """Fork; the child exits 0 if ``check()`` is true, 1 if false, 2 if it raised, and is
    ended by SIGALRM (-14) if it hangs past ``alarm_s``.  The child's exit code."""
    import os
    import signal

    if not hasattr(os, "fork"):
        pytest.skip("no os.fork on this platform")
    pid = os.fork()
    if pid == 0:
        code = 2
        try:
            signal.alarm(alarm_s)
            code = 0 if check() else 1
        finally:
            os._exit(code)
    return os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])


def test_a_process_forked_while_another_threads_batch_has_the_turn_can_march():
    # A process forked (multiprocessing's default start on Linux) while another thread's
    # batch held the turn (KERNEL_LOCK) inherits the lock held, by a thread it does not
    # have: its first batch waited for ever (Ctrl-C still ended the wait of the main thread;
    # a batch from another thread hung).  The child must find the turn free.  The child
    # runs a stand-in call (the lock alone is under test); SIGALRM ends a child that hangs.
    import threading

    from aeroplate.aeroelastic import interruptible

    held, release = threading.Event(), threading.Event()

    def other_batch():
        with interruptible.KERNEL_LOCK:
            held.set()
            release.wait(30)

    other = threading.Thread(target=other_batch)
    other.start()
    try:
        assert held.wait(10)
        code = _exit_code_of_forked(
            lambda: interruptible.interruptible(np.zeros(1, dtype=np.int64), lambda: 7) == 7,
            alarm_s=10)
    finally:
        release.set()
        other.join()
    assert code == 0, code


def _prints_ok(script, env: dict) -> None:
    """Run ``script`` in a real Python subprocess (this environment plus ``env``): it must
    exit 0 having printed "ok"; else its stderr's end is the failure."""
    import os
    import subprocess
    import sys
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                       env={**os.environ, **env}, timeout=600)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]


def test_a_thread_that_outlives_the_main_thread_can_march_batches(tmp_path):
    # The batch's other workers are threads kept for the process.  A concurrent.futures
    # pool for them was shut down by its exit hook when the main thread ended: a study
    # still running on another (non-daemon) thread then failed at its next batch
    # (RuntimeError: "can't register atexit after shutdown", measured against that code).
    # In a real subprocess whose main thread returns at once, a thread's three two-worker
    # batches must each equal the first, and the process must exit 0.
    script = tmp_path / "after_main.py"
    script.write_text(
        "import threading, time\n"
        "import numpy as np\n"
        "import aeroplate\n"
        "from aeroplate.aeroelastic.batch import BatchCase, march_batch\n"
        "s = aeroplate.build(aeroplate.Case.default()).system('rom')\n"
        "cases = [BatchCase(20.0 + i, 1.0, 0.3) for i in range(4)]\n"
        "def study():\n"
        "    time.sleep(0.5)  # the main thread has ended by now\n"
        "    runs = [march_batch(s, cases, workers=2) for _ in range(3)]\n"
        "    assert all(np.array_equal(r.q, runs[0].q, equal_nan=True) for r in runs)\n"
        "    print('ok', flush=True)\n"
        "threading.Thread(target=study).start()\n")
    _prints_ok(script, {"OPENBLAS_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "2"})


def test_a_process_forked_after_a_batch_marches_its_own_batches(rom):
    # When the batch was a numba parallel loop under the OpenMP layer, a process forked
    # after its parent had launched it was terminated by numba at its own first parallel
    # launch ("fork() called from a process already using GNU OpenMP"); a multiprocessing
    # pool (fork: Linux's default start) restarted such workers for ever.  The batch's
    # workers are now Python threads: the child marches its batch, bit-identical to the
    # parent's.
    cases = [BatchCase(20.0, 1.0, 0.05), BatchCase(23.0, 0.5, 0.04)]
    parent = march_batch(rom, cases)  # on this process's worker threads

    def same_batch():
        child = march_batch(rom, cases)
        return all(np.array_equal(child.result(i).q, parent.result(i).q) for i in range(2))

    code = _exit_code_of_forked(same_batch, alarm_s=60)
    assert code == 0, f"the forked child's batch: exit code {code}"


def _long_cases(system, duration):
    """Two perturbed cases at 20 and 23 m/s, 1 deg, of ``duration`` s, statics computed."""
    p = np.zeros(system.n_modes)
    p[:3] = 2e-5
    cases = [BatchCase(u, 1.0, duration, perturbation=p) for u in (20.0, 23.0)]
    for c in cases:
        system.static(c.speed, c.alpha0_deg)
    return cases


def test_the_abort_flag_stops_every_case_within_its_march(rom, monkeypatch):
    # The flag Ctrl-C sets is read before every step, not once per case: set 0.3 s into a
    # batch of two cases of 1000 s (0.8-0.9 x 10^6 steps each, seconds alone), it stops both
    # cases before their end, with the kernel's ABORTED status and the step reached, their
    # histories finite up to it and NaN after.  Without a signal: the kernel is called directly (the
    # helper thread of _interruptible replaced) and a timer thread sets the flag while the
    # GIL-free kernel runs.  A load hoisted out of the step loop would let both complete.
    import threading

    from aeroplate.aeroelastic import batch
    from aeroplate.aeroelastic.kernel import ABORTED

    def abort_later(abort, kernel, *args):
        timer = threading.Timer(0.3, abort.__setitem__, (0, 1))
        timer.start()
        try:
            kernel(*args)
        finally:
            timer.cancel()

    cases = _long_cases(rom, 1000.0)
    march_batch(rom, [BatchCase(20.0, 1.0, 0.01)])  # compiled
    monkeypatch.setattr(batch, "_interruptible", abort_later)
    runs = march_batch(rom, cases, history="tip", workers=2)
    assert runs.status.tolist() == [ABORTED, ABORTED]
    # part-way (a case that only starts after the flag is set, on a single worker thread,
    # stops at step 0)
    assert runs.steps_done.max() > 0 and np.all(runs.steps_done < runs.n_steps)
    for i, k in enumerate(runs.steps_done):
        assert np.isfinite(runs.tip_deflection[i, :k + 1]).all()
        assert np.isnan(runs.tip_deflection[i, k + 1:]).all()


def test_each_speed_of_a_large_study_builds_its_blocks_once(rom_linear):
    # The per-speed blocks are memoized for the last 512 speeds (blocks.py).  A study of
    # more speeds than that must build each speed's blocks once, not again in a second pass
    # over the cases (which an LRU memo of 512 misses entirely: at 2000 speeds that pass
    # took 0.8 s of 6.4 s and held 250 MB of blocks).  Linear cases: cheap statics.
    from aeroplate.aeroelastic.blocks import _blocks

    speeds = 15.0 + 0.0137 * np.arange(520) + 1e-6  # speeds no other test uses
    before = _blocks.cache_info().misses
    runs = march_batch(rom_linear, [BatchCase(float(u), 1.0, 0.003) for u in speeds],
                       history="tip")
    assert runs.completed.all()
    assert _blocks.cache_info().misses - before == speeds.size


def test_docstring_examples(default_model):
    import doctest

    import aeroplate.aeroelastic.batch
    res = doctest.testmod(aeroplate.aeroelastic.batch)
    assert res.failed == 0 and res.attempted > 0


def test_concurrent_batches_under_the_workqueue_layer(tmp_path):
    # numba's workqueue threading layer (its fallback without OpenMP or TBB) terminated the
    # process when two threads launched parallel kernels at once; three threads marching
    # batches together did so (3 of 3 tries) before the batches took turns.  The batch's
    # workers are now Python threads (no parallel kernel); the layer is still the one
    # numba starts (for its thread count).  Each batch must equal the same batch alone.
    script = tmp_path / "batches_together.py"
    script.write_text(
        "import threading\n"
        "import numpy as np\n"
        "import aeroplate\n"
        "from aeroplate.aeroelastic.batch import BatchCase, march_batch\n"
        "s = aeroplate.build(aeroplate.Case.default()).system('rom')\n"
        "cases = [BatchCase(20.0 + i, 1.0, 2.0) for i in range(4)]\n"
        "ref = march_batch(s, cases)\n"
        "out = {}\n"
        "def go(k):\n"
        "    out[k] = march_batch(s, cases)\n"
        "ts = [threading.Thread(target=go, args=(k,)) for k in range(3)]\n"
        "[t.start() for t in ts]\n"
        "[t.join() for t in ts]\n"
        "import numba\n"
        "assert numba.threading_layer() == 'workqueue', numba.threading_layer()\n"
        "assert all(np.array_equal(out[k].q, ref.q, equal_nan=True) for k in range(3))\n"
        "print('ok')\n")
    _prints_ok(script, {"NUMBA_THREADING_LAYER": "workqueue", "OPENBLAS_NUM_THREADS": "1"})
