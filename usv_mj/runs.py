"""Run folders: every long job writes its config, seeds, versions and outputs into one folder."""

from __future__ import annotations

import datetime
import json
import platform
import subprocess
from pathlib import Path

import numpy as np


def versions() -> dict:
    """Versions of the toolkit, Python and the pinned dependencies, and the git commit if any."""
    import mujoco

    info = {"usv_mj": _package_version(), "python": platform.python_version(), "numpy": np.__version__,
            "mujoco": mujoco.__version__, "platform": platform.platform()}
    try:
        root = Path(__file__).resolve().parent.parent
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True, timeout=5)
        if commit.returncode == 0:
            info["git_commit"] = commit.stdout.strip()
            info["git_dirty"] = bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def _package_version() -> str:
    from usv_mj import __version__

    return __version__


def create_run_dir(out: str | Path | None, job: str) -> Path:
    """The folder ``out`` (created), or ``runs/<job>-<UTC timestamp>`` when ``out`` is None."""
    if out is None:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%d-%H%M%S")
        out = Path("runs") / f"{job}-{stamp}"
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_json(path: str | Path, payload) -> None:
    """Write JSON with NaN/inf as null and numpy scalars as numbers."""
    Path(path).write_text(json.dumps(to_jsonable(payload), indent=2) + "\n")


def to_jsonable(value):
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
