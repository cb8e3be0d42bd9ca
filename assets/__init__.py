"""MJCF models and textures shipped with usv-mj."""

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent
