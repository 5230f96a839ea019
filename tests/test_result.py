"""Result files: netCDF that other tools read, with what is needed to repeat the run exactly."""

import json

import numpy as np
import xarray as xr

import tvadapt
from conftest import shortened
from tvadapt.scenarios import loads
from tvadapt.simulation._result import open_result


def test_netcdf_round_trip_and_exact_repeat(tmp_path):
    sc = shortened("paper-two-link", duration=0.3)
    r = tvadapt.simulate(sc)
    path = r.to_netcdf(tmp_path / "run.nc")
    ds = open_result(path)
    np.testing.assert_array_equal(ds["q"].values, r.q)
    np.testing.assert_array_equal(ds["theta"].values, r.theta)
    assert list(ds["estimate"].values) == list(r.design.theta_names)
    assert ds.attrs["controller"] == "taylor-adaptive" and ds.attrs["status"] == "ok"
    assert ds.attrs["tvadapt_version"] == tvadapt.__version__ and ds.attrs["seed"] == 0
    assert ds["tau"].attrs["units"] == "N m"
    # the stored scenario repeats the run bit for bit
    again = tvadapt.simulate(loads(ds.attrs["scenario_toml"]), ds.attrs["controller"])
    np.testing.assert_array_equal(again.q, r.q)
    np.testing.assert_array_equal(again.tau, r.tau)
    # and another netCDF reader (xarray's generic open, netCDF-4/HDF5) sees the same
    with xr.open_dataset(path, engine="h5netcdf") as ds2:
        assert ds2.sizes["time"] == r.t.shape[0]


def test_V_is_computed_on_first_read_and_kept(tmp_path, monkeypatch):
    """V (18) is a pass over the whole log, made only when read: equal to lyapunov_function on the run's log (the
    reference), computed once, and stored in the run's file like any series."""
    from tvadapt.controllers import _lyapunov
    calls = []
    real = _lyapunov.lyapunov_function
    monkeypatch.setattr("tvadapt.simulation._loop.lyapunov_function", lambda *a, **k: calls.append(1) or real(*a, **k))
    sc = shortened("paper-two-link", duration=0.3)
    r = tvadapt.simulate(sc)
    assert calls == []  # not yet read
    from tvadapt.scenarios._plant import Plant
    plant = Plant.from_spec(sc.plant_spec)
    log = {k: getattr(r, k) for k in ("q", "dq", "qd", "dqd", "tau", "theta", "phi_hat", "d_hat", "phi_true", "d_true", "s")}
    want = real(r.design, plant, r.t, r.t0, log)  # V's kinetic part recomputed from q, dq instead of the kernel's
    np.testing.assert_allclose(r.V, want, rtol=1e-12, atol=1e-15)  # one formula, s^T M s summed in another order
    assert r.V is r.V and calls == [1]  # once
    ds = open_result(r.to_netcdf(tmp_path / "run.nc"))
    np.testing.assert_array_equal(ds["V"].values, r.V)


def test_atomic_write_leaves_no_partial_file(tmp_path, monkeypatch):
    sc = shortened("paper-single-link", duration=0.1)
    r = tvadapt.simulate(sc)
    good = r.to_netcdf(tmp_path / "run.nc")
    before = good.read_bytes()

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    try:
        r.to_netcdf(tmp_path / "run.nc")
    except RuntimeError:
        pass
    assert good.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.nc"]


def test_metrics_keys_and_json(tmp_path):
    r = tvadapt.simulate(shortened("paper-single-link", duration=0.5))
    m = r.metrics()
    for k in ("peak_error", "rms_error", "peak_error_settled", "rms_error_settled", "settle_time", "peak_torque",
              "rms_torque", "torque_variation_per_s", "peak_robust_term", "estimates_within_sets"):
        assert k in m
    json.dumps(m)
    e = r.e[:, 0]
    assert m["peak_error"][0] == np.abs(e).max()
    assert m["torque_variation_per_s"][0] == np.abs(np.diff(r.tau[:, 0])).sum() / (r.t[-1] - r.t[0])
