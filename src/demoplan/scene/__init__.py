"""Work-cell layouts: table, zones, blocks, cameras; read from TOML files."""

from demoplan.scene.load import default_scene_path, load_scene, parse_scene
from demoplan.scene.model import COLOURS, Block, Camera, Scene, Table, Zone

__all__ = [
    "COLOURS",
    "Block",
    "Camera",
    "Scene",
    "Table",
    "Zone",
    "default_scene_path",
    "load_scene",
    "parse_scene",
]
