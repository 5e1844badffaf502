"""Writing a finished run to a folder: time series (CSV), metrics (JSON), metadata (JSON)."""

from __future__ import annotations

import json
import math
import platform
import sys
from importlib import metadata as importlib_metadata
from pathlib import Path

PACKAGES = ("eecosim", "numpy", "scipy", "pandas", "matplotlib", "fmpy", "pythonfmu")


def package_versions() -> dict[str, str | None]:
    """Installed versions of the packages a run depends on (None where not installed)."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = None
    out["python"] = sys.version.split()[0]
    out["platform"] = platform.platform()
    return out


def _jsonable(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def write_json(path: str | Path, obj) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(_jsonable(obj), indent=2, sort_keys=False) + "\n")
    tmp.replace(path)
    return path


def write_run(out_dir: str | Path, df, metrics: dict, meta: dict) -> dict[str, Path]:
    """Write ``timeseries.csv``, ``metrics.json`` and ``meta.json`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"timeseries": out / "timeseries.csv", "metrics": out / "metrics.json", "meta": out / "meta.json"}
    df.to_csv(paths["timeseries"], index=False, float_format="%.10g")
    write_json(paths["metrics"], metrics)
    write_json(paths["meta"], {**meta, "versions": package_versions()})
    return paths
