"""mjarm: classic robot-control studies re-run in MuJoCo, checked number by number against their sources."""
try:
    from importlib.metadata import PackageNotFoundError, version

    __version__ = version("mjarm")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without installing
    __version__ = "0.1.0"
