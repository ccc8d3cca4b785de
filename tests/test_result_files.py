"""Every file a result writes says what it holds: a long name on every variable and
coordinate, units on every number, the model choices and the case attached; the flutter
file holds the V-g data of every tracked branch."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from aeroplate.gusts import Harmonic, Sweep


def _datasets(model):
    from aeroplate.aeroelastic.batch import BatchCase, march_batch
    from aeroplate.analyses import harmonic_balance as hb
    from aeroplate.analyses.gust_envelope import gust_envelope
    from aeroplate.analyses.lco_map import lco_map
    from aeroplate.analyses.static import static_report
    from aeroplate.analyses.response import frequency_response, response_vs_speed, \
        sweep_response
    s = model.system("rom")
    yield "simulate", model.simulate(20.0, 1.0, Harmonic(frequency=10.0), 0.3).to_xarray()
    yield "frequency-response", frequency_response(s, 20.0, 1.0, [8.0, 9.0],
                                                   duration=0.3).to_xarray()
    yield "speed response", response_vs_speed(s, 10.0, 1.0, [15.0, 16.0],
                                              duration=0.3).to_xarray()
    yield "sweep", sweep_response(s, 20.0, 1.0,
                                  Sweep(f_start=0.0, f_end=20.0, duration=0.3)).to_xarray()
    yield "lco-map", lco_map(s, 0.0, [30.0], max_duration=0.6).to_xarray()
    yield "lco", model.limit_cycle(30.0, 0.0, 0.3).to_xarray()
    yield "stability", model.stability(20.0, 1.0).to_xarray()
    yield "flutter", model.flutter([0.0], "18:21:1").to_xarray()
    yield "static", static_report(s, 20.0, 1.0).to_xarray()
    yield "gust-envelope", gust_envelope(s, 20.0, 1.0, [0.5, 1.0],
                                         velocity_m_s=0.05).to_xarray()
    yield "harmonic balance", hb.frequency_response_hb(s, 20.0, 1.0, 8.0, 9.0, n_harmonics=3,
                                                       stability=False).to_xarray()
    yield "batch", march_batch(s, [BatchCase(20.0, 1.0, 0.05)]).to_xarray()


def test_every_variable_of_every_result_file_has_a_long_name_and_units(default_model,
                                                                       tmp_path):
    # simulate --out, lco-map --out, flutter and the other to_xarray() files had carried
    # units on some variables and long names on few (a newcomer could not tell what
    # 'growth' or 'settled' meant); each is written and read back as a user would
    for name, ds in _datasets(default_model):
        path = tmp_path / f"{name.replace(' ', '_')}.nc"
        ds.to_netcdf(path, engine="h5netcdf")
        with xr.open_dataset(path, engine="h5netcdf") as back:
            missing = [(str(v), key) for v in list(back.data_vars) + list(back.coords)
                       for key in ("long_name", "units")
                       if key not in back[v].attrs and
                       (key == "long_name" or back[v].dtype.kind in "fiub")]
            assert not missing, (name, missing)
            if name != "batch":  # a batch's cases carry their own speeds, not a case file
                assert back.attrs.get("model_choices") == "reference-work", name
                assert "case_toml" in back.attrs and "package_version" in back.attrs, name


def test_the_flutter_file_holds_the_vg_data_of_every_branch(default_model, tmp_path):
    # the newcomer had to rebuild the V-g curves from `branches`; the file holds them on
    # the scan's speeds, equal to the branches' own values there
    fl = default_model.flutter([0.0, 1.0], "5:30:1")
    ds = fl.to_xarray()
    for i, scan in enumerate(fl.branches):
        for j, b in enumerate(scan.branches):
            at = np.isin(b.speeds, fl.speeds)
            cols = np.isin(fl.speeds, b.speeds)
            np.testing.assert_array_equal(ds.branch_damping_ratio.values[i, j, cols],
                                          b.damping_ratio[at])
            np.testing.assert_array_equal(ds.branch_frequency.values[i, j, cols],
                                          b.frequency_hz[at])
            assert ds.branch_artifact.values[i, j] == int(b.artifact)
        assert (ds.branch_artifact.values[i, len(scan.branches):] == -1).all()
    # the artifact branch (modes 7-8 on the published lattice) is unstable (negative
    # damping) at 30 m/s, where the physical modes 1-3 branch has an onset at 20.2 m/s
    art = ds.branch_artifact.values[0] == 1
    assert art.any() and (ds.branch_damping_ratio.values[0, art, -1] < 0).any()
    # a scan without boundaries keeps the types of its (empty) boundary variables
    empty = default_model.flutter([0.0], [5.0, 6.0], track=False).to_xarray()
    assert empty.sizes["boundary"] == 0 and empty.boundary_kind.dtype.kind == "U"
    empty.to_netcdf(tmp_path / "empty.nc", engine="h5netcdf")


@pytest.mark.slow
def test_a_converged_onset_lies_where_a_finer_lattice_puts_it(tmp_path):
    # flutter --converge on the study configuration extrapolates the modes 1-3 onset over
    # km = 15, 20, 30 (38.69, 39.43, 40.07 m/s: 40.86 +- 1.01 m/s, observed order 1.45); the
    # lattice of km = 40 must put it between the finest grid and the limit, within the
    # stated uncertainty of the limit (the uncertainty is the grid convergence index of
    # the finest grid, so a finer grid's value is the check it promises)
    import aeroplate
    from aeroplate.analyses.convergence import grid_sequence
    from aeroplate.case import Case
    study = Case.from_toml(str(__import__("pathlib").Path(__file__).resolve().parent.parent /
                               "examples" / "cases" / "study-configuration.toml"))
    fl = aeroplate.build(study).flutter([0.0], "30:50:0.5", converge=True)
    (c,) = [c for c in fl.converged[0] if c.branch == "modes 1-3"]
    assert c.asymptotic and c.uncertainty_m_s < 0.05 * c.speed_m_s, c
    (km40,) = grid_sequence(study, (40 / 15,))
    fine = aeroplate.build(km40).flutter([0.0], "30:50:0.5").branches[0].first_physical_onset
    finest = c.grids[-1][1]
    assert finest < fine["speed_m_s"] <= c.speed_m_s + c.uncertainty_m_s, (c, fine)
    assert abs(fine["speed_m_s"] - c.speed_m_s) <= c.uncertainty_m_s, (c, fine)


@pytest.mark.slow
def test_a_converged_onset_on_a_new_wing_lies_where_a_finer_lattice_puts_it():
    # the same promise on another planform, converging from above: a PMMA rectangle
    # (0.10 m chord, 0.30 m span, 1.5 mm, mesh level 2) gives 24.46, 24.41, 24.31 m/s at
    # km = 15, 20, 30 (limit 24.06 +- 0.31 m/s, observed order 0.89); km = 40 must lie
    # between the finest grid and the limit's band (measured 24.20 m/s)
    import dataclasses

    import aeroplate
    from aeroplate.analyses.convergence import grid_sequence
    from aeroplate.case import Case, FiniteElements
    wing = Case.new(root_chord=0.10, semi_span=0.30, thickness=0.0015, material="pmma")
    wing = dataclasses.replace(wing, fe=FiniteElements(mesh_level=2))
    fl = aeroplate.build(wing).flutter([0.0], "10:40:1", converge=True)
    (c,) = [c for c in fl.converged[0] if c.branch == "modes 1-3" and c.kind == "onset"]
    (km40,) = grid_sequence(wing, (40 / 15,))
    fine = aeroplate.build(km40).flutter([0.0], "10:40:1").branches[0].first_physical_onset
    finest = c.grids[-1][1]
    low, high = sorted((finest, c.speed_m_s))
    assert low - c.uncertainty_m_s <= fine["speed_m_s"] <= high, (c, fine)
    assert abs(fine["speed_m_s"] - c.speed_m_s) <= c.uncertainty_m_s, (c, fine)
