"""Model stage: scene files, robots (Pinocchio), contacts, J, G, K, B, Mh, Mo, preload."""

from geograsp.model.geometry import Contact
from geograsp.model.grasp import GraspModel, build_model
from geograsp.model.report import dumps, format_model, model_to_json
from geograsp.model.robot import Robot, load_robot
from geograsp.model.scene import Scene, load_scene, parse_scene

__all__ = [
    "Contact",
    "GraspModel",
    "Robot",
    "Scene",
    "build_model",
    "dumps",
    "format_model",
    "load_robot",
    "load_scene",
    "model_to_json",
    "parse_scene",
]
