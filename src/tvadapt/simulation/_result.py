"""One result object per run: what happened, with labels, readable by other tools (netCDF)."""

from __future__ import annotations

import hashlib
import platform
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._errors import ScenarioError

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.figure import Figure

    from .._types import PathLike
    from ..controllers._design import Design
    from ..scenarios._scenario import Scenario
from .._files import write_atomic

CHECKSUM_ATTR = "tvadapt_sha256"  # SHA-256 of every variable, coordinate and attribute but itself
DATA_CHECKSUM_ATTR = "data_sha256"  # SHA-256 of the variables, scenario, controller and seed only: equal on every rerun

SERIES = ("q", "dq", "q_meas", "dq_meas", "qd", "dqd", "tau", "tau_cmd", "robust", "s", "theta",
          "phi_hat", "d_hat", "phi_true", "d_true")


class _OnDemand:
    """A Result field that may be given as a function of no arguments, called on the first read and its value kept:
    ``V`` (18) costs a pass over the whole log (0.6 ms of a 20 s two-link run), paid only by a run whose V is read
    (its metrics, its figure, its file)."""

    def __set_name__(self, owner, name):
        self.slot = "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:
            return None  # the field's default
        value = obj.__dict__[self.slot]
        if callable(value):
            value = obj.__dict__[self.slot] = value()
        return value

    def __set__(self, obj, value):
        obj.__dict__[self.slot] = value


@dataclass(eq=False)
class Result:
    """A run at the control rate.

    ``t`` (N,), plant ``q``, ``dq``, measured ``q_meas``, ``dq_meas``, applied ``tau`` and
    commanded ``tau_cmd`` (N, n); desired ``qd``, ``dqd``, ``s`` (= e_v) and the robust term
    ``robust`` (N, n_controlled); estimates ``theta`` (N, n_theta) named by
    ``design.theta_names``; estimated and true design-model parameters ``phi_hat``/``phi_true``
    and disturbances ``d_hat``/``d_true``; the Lyapunov function ``V`` (18); ``t0`` the start of
    each sample's interval; ``status`` ("ok", "diverged" or "reflex": the torque-rate reflex), ``message``, ``complete``.
    """

    scenario: Scenario
    controller: str
    design: Design
    t: np.ndarray
    t0: np.ndarray
    status: str
    message: str
    complete: bool
    q: np.ndarray
    dq: np.ndarray
    q_meas: np.ndarray
    dq_meas: np.ndarray
    qd: np.ndarray
    dqd: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    robust: np.ndarray
    s: np.ndarray
    theta: np.ndarray
    phi_hat: np.ndarray
    d_hat: np.ndarray
    phi_true: np.ndarray | None = None
    d_true: np.ndarray | None = None
    V: np.ndarray | None = _OnDemand()  # type: ignore[assignment]  # an array, None, or a function giving it
    extra: dict = field(default_factory=dict)

    @property
    def e(self) -> np.ndarray:
        """Tracking error of the controlled joints, from the true plant state."""
        return self.q[:, self.design.joints] - self.qd

    def metrics(self) -> dict:
        """The figures of merit as a dict: peak and RMS tracking error (after ``loop.settle_time`` too), peak and RMS
        torque, torque variation, peak robust term, estimates within their sets, status (docs/conventions.md)."""
        from ._metrics import compute_metrics
        return compute_metrics(self)

    def plot(self, path: PathLike | None = None) -> Figure:
        """A summary figure (tracking error, torques, estimates); saved to ``path`` if given."""
        from ..output._figures import plot_result
        return plot_result(self, path)

    def to_xarray(self) -> xr.Dataset:
        """The run as a labelled ``xarray.Dataset``: every series with its units on the time, joint, controlled-joint,
        estimate and parameter coordinates; the scenario's TOML, seed, status, versions and checksums as attributes
        (``to_netcdf`` writes the same)."""
        import xarray as xr

        from .._version import __version__
        from ..scenarios._io import dumps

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
        data: dict[str, tuple] = {}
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
                   "complete": int(self.complete), **versions()},
        )
        ds.attrs[DATA_CHECKSUM_ATTR] = data_checksum(ds)
        ds.attrs[CHECKSUM_ATTR] = dataset_checksum(ds)
        return ds

    @classmethod
    def from_dataset(cls, ds) -> Result:
        """The Result of a (verified) result file: the design is rebuilt from the stored scenario."""
        from ..controllers._build import build_design
        from ..scenarios._io import loads

        sc = loads(ds.attrs["scenario_toml"], "stored scenario")
        controller = str(ds.attrs["controller"])
        D = build_design(sc, controller)
        arrays = {k: np.asarray(ds[k].values) for k in SERIES if k in ds}
        return cls(scenario=sc, controller=controller, design=D, t=np.asarray(ds["time"].values),
                   t0=np.asarray(ds["t0"].values), V=np.asarray(ds["V"].values) if "V" in ds else None,
                   status=str(ds.attrs["status"]), message=str(ds.attrs["message"]),
                   complete=bool(int(ds.attrs["complete"])), **arrays)  # type: ignore[arg-type]  # the series

    def to_netcdf(self, path: PathLike) -> Path:
        """Write the run to netCDF-4 (HDF5), atomically: a crash leaves the old file or the new one."""
        path = Path(path)
        ds = self.to_xarray()
        return write_atomic(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))


def versions() -> dict:
    """What produced a result: tvadapt and its dependencies' versions, Python, the machine."""
    from importlib.metadata import PackageNotFoundError, version
    out = {"python_version": platform.python_version(), "platform": f"{sys.platform}-{platform.machine()}"}
    for pkg in ("numpy", "xarray", "h5netcdf", "h5py", "numba"):
        try:
            out[f"{pkg}_version"] = version(pkg)
        except PackageNotFoundError:
            out[f"{pkg}_version"] = "not installed"
    return out


def _norm(v) -> bytes:
    a = np.asarray(v)
    if a.dtype.kind in "OUS":
        return ("\x1f".join(str(x) for x in a.ravel().tolist())).encode("utf-8")
    if a.dtype.kind == "b":
        a = a.astype(np.int64)
    a = np.ascontiguousarray(a.astype(a.dtype.newbyteorder("<")))
    return f"{a.dtype.str}{a.shape}".encode() + a.tobytes()


def dataset_checksum(ds) -> str:
    """SHA-256 over every variable (name, dims, dtype, shape, bytes, attributes) and the dataset's
    attributes (the stored scenario among them), in sorted order; the checksum attribute itself is left out."""
    h = hashlib.sha256()
    for name in sorted(ds.variables):
        v = ds.variables[name]
        h.update(b"\x00var:" + str(name).encode() + repr(tuple(v.dims)).encode())
        h.update(_norm(v.values))
        for k in sorted(v.attrs):
            h.update(b"\x00vattr:" + k.encode() + _norm(v.attrs[k]))
    for k in sorted(ds.attrs):
        if k != CHECKSUM_ATTR:
            h.update(b"\x00attr:" + k.encode() + _norm(ds.attrs[k]))
    return h.hexdigest()


def data_checksum(ds) -> str:
    """SHA-256 of what a run computed (variables) and what it was asked (scenario, controller, seed),
    without versions or platform: two reruns of a scenario and seed have the same one."""
    h = hashlib.sha256()
    for name in sorted(ds.variables):
        h.update(b"\x00var:" + str(name).encode() + repr(tuple(ds.variables[name].dims)).encode())
        h.update(_norm(ds.variables[name].values))
    for k in ("scenario_toml", "controller", "seed", "status", "message", "complete"):
        h.update(b"\x00attr:" + k.encode() + _norm(ds.attrs[k]))
    return h.hexdigest()


# what a result file must say about itself (attribute: the type it has), checked by identity()
IDENTITY = {"scenario": str, "controller": str, "seed": int, "status": str, "message": str, "tvadapt_version": str,
            "scenario_toml": str, "complete": int}


def identity(ds, path) -> dict:
    """What made a (verified) result file: its IDENTITY attributes, each present and of its type, plus the versions
    (``?`` where absent). A file re-checksummed after a field was removed or retyped is a one-line ScenarioError
    naming the field, not a KeyError."""
    out = {}
    for key, kind in IDENTITY.items():
        if key not in ds.attrs:
            raise ScenarioError(f"{path}: not a complete tvadapt result file: the attribute {key!r} is missing")
        v = ds.attrs[key]
        v = v.item() if isinstance(v, np.generic) or (isinstance(v, np.ndarray) and v.shape == ()) else v
        ok = isinstance(v, str) if kind is str else isinstance(v, int | np.integer) and not isinstance(v, bool)
        if not ok:
            raise ScenarioError(f"{path}: the attribute {key!r} must be {'text' if kind is str else 'an integer'}, "
                                f"got {type(v).__name__} {str(v)[:40]!r}")
        out[key] = v
    for key in ("data_sha256", "numpy_version"):
        v = ds.attrs.get(key, "?")
        out[key] = v if isinstance(v, str) else "?"
    return out


def open_result(path, verify: bool = True):
    """Read a result file back as an xarray Dataset (the scenario is in ``attrs['scenario_toml']``).

    The file must be whole: unreadable files, files without tvadapt's checksum and files whose
    contents do not match it raise a one-line ScenarioError naming the file.
    """
    import xarray as xr
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such result file")
    problem = None
    # a damaged file's half-built h5netcdf handle complains (AttributeError in File.__del__) when it
    # is freed, which happens as the exception is dropped: keep that noise out while reading
    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        try:
            ds = xr.load_dataset(path, engine="h5netcdf")
        except Exception as exc:  # h5py/h5netcdf raise many kinds on a damaged file
            problem = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if problem is not None:
            import gc
            gc.collect()
    finally:
        sys.unraisablehook = hook
    if problem is not None:
        raise ScenarioError(f"{path}: not a readable result file (damaged or not netCDF-4: {problem})")
    if verify:
        stored = ds.attrs.get(CHECKSUM_ATTR)
        if stored is None:
            raise ScenarioError(f"{path}: not a tvadapt result file (no {CHECKSUM_ATTR} attribute)")
        try:
            actual = dataset_checksum(ds)
        except Exception as exc:  # pragma: no cover - damaged attribute types
            raise ScenarioError(f"{path}: damaged result file ({type(exc).__name__})") from None
        if actual != str(stored):
            raise ScenarioError(f"{path}: checksum mismatch: the file is damaged or was changed "
                                f"(stored {str(stored)[:12]}..., contents {actual[:12]}...); rerun to regenerate it")
    return ds


def load_result(path: PathLike) -> Result:
    """A verified result file back as a :class:`Result`."""
    ds = open_result(path)
    try:
        return Result.from_dataset(ds)
    except KeyError as exc:
        raise ScenarioError(f"{path}: not a tvadapt result file (missing {exc})") from None
