"""Test-wide setup: headless rendering (MuJoCo reads MUJOCO_GL at its first import) and the ``gl`` fixture.

A test that draws frames takes the ``gl`` fixture: it is skipped, with the reason, where no OpenGL context can
be made (no EGL / OSMesa library, no GPU driver); CI has EGL, so there it runs.
"""

import functools
import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@functools.cache
def gl_unavailable() -> str | None:
    """Why no offscreen OpenGL context can be made here (None when one can): one 16 x 16 render is tried."""
    try:
        import mujoco

        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        with mujoco.Renderer(model, 16, 16) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as error:  # every failure to make a context means the same: no rendering here
        return f"no offscreen OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {type(error).__name__}: " \
               f"{error}"
    return None


@pytest.fixture(scope="session")
def gl() -> None:
    """Skip the test where offscreen rendering is unavailable (see :func:`gl_unavailable`)."""
    reason = gl_unavailable()
    if reason is not None:
        pytest.skip(reason)
