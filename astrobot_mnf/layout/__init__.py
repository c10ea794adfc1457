"""Focal-plane layouts: the model, the JSON format, the hex generator, presets."""

from astrobot_mnf.layout.hexgrid import (
    GEOMETRIES,
    PITCHES,
    PRESETS,
    HexSpec,
    RobotGeometry,
    generate_hex,
    preset_layout,
)
from astrobot_mnf.layout.io import layout_from_dict, layout_to_dict, load_layout, save_layout
from astrobot_mnf.layout.model import Capsule, Layout, Obstacle, Robot, RobotArrays
from astrobot_mnf.layout.presets import DEFAULT_LAYOUT, bundled_layout_path, bundled_layouts

__all__ = [
    "Capsule",
    "Obstacle",
    "Layout",
    "Robot",
    "RobotArrays",
    "HexSpec",
    "RobotGeometry",
    "GEOMETRIES",
    "PITCHES",
    "PRESETS",
    "generate_hex",
    "preset_layout",
    "load_layout",
    "save_layout",
    "layout_from_dict",
    "layout_to_dict",
    "DEFAULT_LAYOUT",
    "bundled_layout_path",
    "bundled_layouts",
]
