"""``~/apply_link_wrench`` messages (sim_robot_node.wrenches.parse_wrench): the frame and the axes,
and what is refused, with a message that names the problem."""
from __future__ import annotations

from geometry_msgs.msg import WrenchStamped

from sim_robot_node.wrenches import parse_wrench


def wrench(frame: str, z: float = -5.0) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.frame_id = frame
    msg.wrench.force.z = z
    return msg


def test_frames_axes_and_refusals() -> None:
    key, w = parse_wrench(wrench("tool0@world"), 1.5)
    assert key == ("tool0", "world") and w.force == (0.0, 0.0, -5.0) and w.t_start == 1.5
    assert parse_wrench(wrench("tool0"), 0.0)[0] == ("tool0", "local")
    assert parse_wrench(wrench(""), 0.0) == "empty header.frame_id (a link or frame of the model, or <frame>@world)"
    assert parse_wrench(wrench("@world"), 0.0) == (
        "no frame name in header.frame_id '@world' (a link or frame of the model, or <frame>@world)")
    assert parse_wrench(wrench("tool0", float("nan")), 0.0).startswith("non-finite wrench [0.0, 0.0, nan")
