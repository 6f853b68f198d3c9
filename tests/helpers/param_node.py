"""Target node for the CLI tests: typed parameters and two periodic topics.

Run as a script: ``python param_node.py [node_name]`` (default ``cli_test_node``).
"""
import sys

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

JOINTS = ['joint1', 'joint2']
ARRAY_LENGTH = 200  # longer than ros2cli's 128-element truncation
PERIOD = 0.02  # 50 Hz


class ParamNode(Node):
    """Declares one parameter of each common kind and publishes at 50 Hz."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.declare_parameter('gain', 1.5, ParameterDescriptor(
            description='Proportional gain',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10.0)],
            read_only=False))
        self.declare_parameter('frame', 'base_link', ParameterDescriptor(
            description='Frame of reference', read_only=True))
        self.declare_parameter('count', 3, ParameterDescriptor(description='Sample count'))
        self.declare_parameter('weights', [1.0, 2.0])
        self.declare_parameter('offsets', [0.0, 0.5])
        self.declare_parameter('joints', JOINTS)
        self.declare_parameter('enabled', True)
        self.declare_parameter('limits.upper', 2.5)
        self.add_on_set_parameters_callback(self._on_set)
        self._joint_pub = self.create_publisher(JointState, '/joint_states', 10)
        self._array_pub = self.create_publisher(
            Float64MultiArray, '/effort_controller/commands', 10)
        self._tick = 0
        self.create_timer(PERIOD, self._publish)
        self.paused = False
        self.create_service(SetBool, '~/pause', self._pause)
        self.create_service(Trigger, '~/_hidden_reset', lambda request, response: response)

    def _pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.paused = request.data
        response.success = True
        response.message = 'paused' if request.data else 'running'
        return response

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name == 'count' and param.value < 0:
                return SetParametersResult(successful=False, reason='count must be >= 0')
        return SetParametersResult(successful=True)

    def _publish(self) -> None:
        self._tick += 1
        state = JointState()
        state.header.stamp = self.get_clock().now().to_msg()
        state.header.frame_id = 'world'
        state.name = JOINTS
        state.position = [0.5, -0.25]
        state.velocity = [0.0, 1.0]
        self._joint_pub.publish(state)
        self._array_pub.publish(Float64MultiArray(data=[float(i) for i in range(ARRAY_LENGTH)]))


def main() -> None:
    rclpy.init()
    node = ParamNode(sys.argv[1] if len(sys.argv) > 1 else 'cli_test_node')
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
