"""The kernel cache (usv_mj.jit): an edit of a compiled helper reaches every cached kernel that calls it.

numba's own cache index checks only the kernel's own source file, so a kernel that calls a helper from another
module keeps the old helper after an edit of that module (the control case below shows it). The cache folder is
keyed by the source of every kernel module, so the edit starts a fresh cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numba

from usv_mj.jit import CACHE_DIR, kernel_sources_key
from usv_mj.geometry import cpa

HELPER = "from usv_mj.jit import njit\n\n\n@njit\ndef helper(x):\n    return x + {value}\n"
KERNEL = ("from usv_mj.jit import njit\nfrom kernels.helper import helper\n\n\n"
          "@njit\ndef run(x):\n    return helper(x)\n")


def write_package(root: Path, value: int) -> Path:
    package = root / "kernels"
    package.mkdir(exist_ok=True)
    (package / "__init__.py").write_text("")
    (package / "helper.py").write_text(HELPER.format(value=value))
    (package / "kernel.py").write_text(KERNEL)
    (package / "notes.py").write_text("TEXT = 'no kernels here'\n")
    return package


def run_kernel(root: Path, cache: Path, keyed: bool) -> int:
    """Import the package in a fresh interpreter with the keyed cache (or numba's plain one) and call the kernel."""
    setup = (f"configure_cache({str(root / 'kernels')!r}, {str(cache)!r})" if keyed
             else f"numba.config.CACHE_DIR = {str(cache)!r}")
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(root)!r})
        import numba
        from usv_mj.jit import configure_cache
        {setup}
        from kernels.kernel import run
        print(run(1))
    """)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True)
    return int(out.stdout.split()[-1])


def test_key_changes_with_any_kernel_module_only(tmp_path):
    package = write_package(tmp_path, 1)
    key = kernel_sources_key(package)
    (package / "notes.py").write_text("TEXT = 'still no kernels'\n")
    assert kernel_sources_key(package) == key  # a module without kernels does not invalidate the cache
    (package / "helper.py").write_text(HELPER.format(value=2))
    assert kernel_sources_key(package) != key
    (package / "helper.py").write_text(HELPER.format(value=1))
    assert kernel_sources_key(package) == key  # the key is of the source, not of the file's time stamp


def test_an_edited_helper_reaches_its_cached_caller(tmp_path):
    write_package(tmp_path, 1)
    keyed, plain = tmp_path / "keyed", tmp_path / "plain"
    assert run_kernel(tmp_path, keyed, True) == run_kernel(tmp_path, plain, False) == 2
    assert any(keyed.rglob("*.nbi")) and any(plain.rglob("*.nbi"))  # both kernels were cached
    write_package(tmp_path, 5)  # edit the helper only: the kernel's own file is unchanged
    assert run_kernel(tmp_path, keyed, True) == 6
    assert run_kernel(tmp_path, plain, False) == 2  # numba's plain cache keeps the stale helper


def test_usv_mj_uses_the_keyed_cache():
    cpa([0.0, 0.0], [1.0, 0.0], [100.0, 0.0], [-1.0, 0.0])  # a compiled kernel of the package
    # (the key of this process's sources; an edit since the import would have changed it)
    assert numba.config.CACHE_DIR == str(CACHE_DIR) and CACHE_DIR.is_dir()
    assert len(CACHE_DIR.name) == 16 and int(CACHE_DIR.name, 16) >= 0
    assert any(CACHE_DIR.rglob("*.nbi"))  # the kernels imported so far are cached there
