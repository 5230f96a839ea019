"""tvadapt's version, from the installed package's metadata (a source tree without metadata: ``0.0.0+src``)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("tvadapt")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+src"
