"""One result object per run: what happened, with labels, readable by other tools (netCDF)."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SERIES = ("q", "dq", "q_meas", "dq_meas", "qd", "dqd", "tau", "tau_cmd", "robust", "s", "theta",
          "phi_hat", "d_hat", "phi_true", "d_true")


@dataclass(eq=False)
class Result:
    """A run at the control rate.

    ``t`` (N,), plant ``q``, ``dq``, measured ``q_meas``, ``dq_meas``, applied ``tau`` and
    commanded ``tau_cmd`` (N, n); desired ``qd``, ``dqd``, ``s`` (= e_v) and the robust term
    ``robust`` (N, n_controlled); estimates ``theta`` (N, n_theta) named by
    ``design.theta_names``; estimated and true design-model parameters ``phi_hat``/``phi_true``
    and disturbances ``d_hat``/``d_true``; the Lyapunov function ``V`` (18); ``t0`` the start of
    each sample's interval; ``status`` ("ok" or "diverged"), ``message``, ``complete``.
    """

    scenario: object
    controller: str
    design: object
    t: np.ndarray
    t0: np.ndarray
    V: np.ndarray | None
    status: str
    message: str
    complete: bool
    q: np.ndarray = None
    dq: np.ndarray = None
    q_meas: np.ndarray = None
    dq_meas: np.ndarray = None
    qd: np.ndarray = None
    dqd: np.ndarray = None
    tau: np.ndarray = None
    tau_cmd: np.ndarray = None
    robust: np.ndarray = None
    s: np.ndarray = None
    theta: np.ndarray = None
    phi_hat: np.ndarray = None
    d_hat: np.ndarray = None
    phi_true: np.ndarray | None = None
    d_true: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    @property
    def e(self) -> np.ndarray:
        """Tracking error of the controlled joints, from the true plant state."""
        return self.q[:, self.design.joints] - self.qd

    def metrics(self) -> dict:
        from .metrics import compute_metrics
        return compute_metrics(self)

    def plot(self, path=None):
        """A summary figure (tracking error, torques, estimates); saved to ``path`` if given."""
        from .plotting import plot_result
        return plot_result(self, path)

    def to_xarray(self):
        import xarray as xr

        from . import __version__
        from .scenarios.io import dumps

        D = self.design
        n = self.q.shape[1]
        joint = [f"joint{j + 1}" for j in range(n)]
        cj = [joint[j] for j in D.joints]
        dims = {"q": "joint", "dq": "joint", "q_meas": "joint", "dq_meas": "joint", "tau": "joint",
                "tau_cmd": "joint", "qd": "controlled_joint", "dqd": "controlled_joint",
                "robust": "controlled_joint", "s": "controlled_joint", "d_hat": "controlled_joint",
                "d_true": "controlled_joint", "theta": "estimate", "phi_hat": "parameter",
                "phi_true": "parameter"}
        units = {"q": "rad", "dq": "rad/s", "q_meas": "rad", "dq_meas": "rad/s", "tau": "N m",
                 "tau_cmd": "N m", "qd": "rad", "dqd": "rad/s", "robust": "N m", "s": "rad/s",
                 "d_hat": "N m", "d_true": "N m"}
        data = {}
        for k in SERIES:
            v = getattr(self, k)
            if v is None:
                continue
            data[k] = (("time", dims[k]), v, {"units": units[k]} if k in units else {})
        data["e"] = (("time", "controlled_joint"), self.e, {"units": "rad", "long_name": "q - q_d"})
        data["t0"] = (("time",), self.t0, {"units": "s", "long_name": "start of the current interval"})
        if self.V is not None:
            data["V"] = (("time",), self.V, {"long_name": "Lyapunov function (18)"})
        ds = xr.Dataset(
            data,
            coords={"time": ("time", self.t, {"units": "s"}), "joint": joint, "controlled_joint": cj,
                    "estimate": list(D.theta_names), "parameter": list(D.model.parameter_names)},
            attrs={"title": f"tvadapt run: {self.scenario.name} / {self.controller}",
                   "scenario_toml": dumps(self.scenario), "scenario": self.scenario.name,
                   "controller": self.controller, "seed": int(self.scenario.seed),
                   "tvadapt_version": __version__, "status": self.status, "message": self.message,
                   "complete": int(self.complete)},
        )
        return ds

    def to_netcdf(self, path) -> Path:
        """Write the run to netCDF-4 (HDF5), atomically: a crash leaves the old file or the new one."""
        path = Path(path)
        ds = self.to_xarray()
        return write_atomic(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))


def write_atomic(path: Path, write) -> Path:
    """Call ``write(tmp_path)``, flush it to disk, then rename over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_text_atomic(path, text: str) -> Path:
    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    return write_atomic(Path(path), w)


def open_result(path):
    """Read a result file back as an xarray Dataset (the scenario is in ``attrs['scenario_toml']``)."""
    import xarray as xr
    return xr.load_dataset(path, engine="h5netcdf")
