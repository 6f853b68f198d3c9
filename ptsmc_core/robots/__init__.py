"""Robot models: a Pinocchio-backed RobotModel, the paper's built-in arms, URDF / example-robot-data loaders."""

from .model import RobotModel
from .registry import ROBOT_NAMES, RobotSpec, build_robot, robot_description, robot_pair
from .rrp import (
    RRP_A_LABEL,
    RRP_B_LABEL,
    RRP_DEFAULT,
    RRP_EFFORT_LIMIT,
    RRPParams,
    build_rrp_a,
    build_rrp_b,
    rrp_a_closed_form,
    rrp_b_closed_form,
)
from .two_link import (
    TWO_LINK_EFFORT_LIMIT,
    TWO_LINK_LABEL,
    TWO_LINK_NOMINAL,
    TWO_LINK_TRUE,
    TwoLinkParams,
    build_two_link,
    two_link_closed_form,
)
from .urdf import (
    ERD_DEFAULT_JOINTS,
    ERD_LIMIT_DEFAULTS,
    ERD_ROBOTS,
    HOME_CONFIGURATIONS,
    configure_model,
    example_robot_data_names,
    from_example_robot_data,
    from_urdf,
)

__all__ = [
    "ERD_DEFAULT_JOINTS",
    "ERD_LIMIT_DEFAULTS",
    "ERD_ROBOTS",
    "HOME_CONFIGURATIONS",
    "ROBOT_NAMES",
    "RRP_A_LABEL",
    "RRP_B_LABEL",
    "RRP_DEFAULT",
    "RRP_EFFORT_LIMIT",
    "TWO_LINK_LABEL",
    "TWO_LINK_NOMINAL",
    "TWO_LINK_EFFORT_LIMIT",
    "TWO_LINK_TRUE",
    "RRPParams",
    "RobotModel",
    "RobotSpec",
    "TwoLinkParams",
    "build_robot",
    "build_two_link",
    "build_rrp_a",
    "build_rrp_b",
    "configure_model",
    "example_robot_data_names",
    "from_example_robot_data",
    "from_urdf",
    "robot_description",
    "robot_pair",
    "rrp_a_closed_form",
    "rrp_b_closed_form",
    "two_link_closed_form",
]
