# Sourced by ./usv-mj and ./run-tests: create or reuse .venv and install the project into it.
# Reinstalls when pyproject.toml changes (its hash is kept in .venv/.usv-mj-installed).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${USV_MJ_VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
  echo "usv-mj: creating virtual environment in $VENV" >&2
  "$PYTHON" -m venv "$VENV"
fi
stamp="$VENV/.usv-mj-installed"
want="$(sha256sum "$ROOT/pyproject.toml" | cut -d' ' -f1)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "usv-mj: installing the project and its pinned dependencies (first run takes a few minutes)" >&2
  # (this machine's pip config names local package folders that may be missing: drop those warnings)
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -e "$ROOT[test]" 2>&1 \
    | grep -v "is ignored: it is neither a file nor a directory" >&2 || true
  "$VENV/bin/python" -c "import usv_mj, mujoco, torch" || { echo "usv-mj: installation failed" >&2; exit 1; }
  echo "$want" > "$stamp"
fi
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# Compiled kernels are cached under usv_mj/__pycache__/numba/<key of the kernel sources> (usv_mj/jit.py); numba's
# default per-file caches beside the sources are never read again: remove any left from earlier versions.
find "$ROOT/usv_mj" -path '*/__pycache__/*' -not -path '*/__pycache__/numba/*' \( -name '*.nbi' -o -name '*.nbc' \) \
  -delete 2>/dev/null || true
