"""`ptsmc param|topic|node` against a real target node over loopback (no mocked rclpy)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import pytest
import yaml

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
TARGET = Path(__file__).resolve().parent / 'helpers' / 'param_node.py'
NODE = '/cli_test_node'
ENV = {  # conftest.py put LOCALHOST discovery and this process's private ROS_DOMAIN_ID in os.environ
    **os.environ,
    'PYTHONPATH': os.pathsep.join(filter(None, [str(REPO), os.environ.get('PYTHONPATH')])),
}
# Stand-in for the `ptsmc` console script: the three verb modules under one parser.
RUNNER = '\n'.join([
    'import argparse, sys',
    'from ptsmc_ros.cli import node, param, topic',
    "parser = argparse.ArgumentParser(prog='ptsmc'); sub = parser.add_subparsers(required=True)",
    'for module in (param, topic, node): module.register(sub)',
    'args = parser.parse_args(); sys.exit(args.func(args))',
])


class Result(NamedTuple):
    returncode: int
    stdout: str
    stderr: str


def ptsmc_all(*commands: list[str], timeout: float = 30.0) -> list[Result]:
    """Run several CLI invocations concurrently (each one discovers the graph on its own)."""
    procs = [subprocess.Popen(
        [sys.executable, '-c', RUNNER, *command], cwd=REPO, env=ENV, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE) for command in commands]
    results = []
    try:
        for proc in procs:
            stdout, stderr = proc.communicate(timeout=timeout)
            results.append(Result(proc.returncode, stdout, stderr))
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return results


def ptsmc(*argv: str) -> Result:
    return ptsmc_all(list(argv))[0]


def assert_one_line_error(result: Result, message: str) -> None:
    assert result.returncode != 0
    assert result.stdout == ''
    assert result.stderr == message + '\n'


@pytest.fixture(scope='module', autouse=True)
def target() -> Iterator[subprocess.Popen]:
    proc = subprocess.Popen([sys.executable, str(TARGET)], cwd=REPO, env=ENV)
    try:
        yield proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_param_list() -> None:
    plain, typed = ptsmc_all(['param', 'list', NODE], ['param', 'list', 'cli_test_node',
                                                       '--param-type'])
    assert plain.returncode == 0, plain.stderr
    names = plain.stdout.splitlines()
    assert names == sorted(names)
    assert {'  count', '  frame', '  gain', '  limits.upper', '  use_sim_time'} <= set(names)
    assert typed.returncode == 0, typed.stderr
    assert '  gain (type: double)' in typed.stdout.splitlines()
    assert '  joints (type: string array)' in typed.stdout.splitlines()


def test_param_get_formats() -> None:
    expected = {
        'limits.upper': 'Double value is: 2.5',
        'count': 'Integer value is: 3',
        'frame': 'String value is: base_link',
        'enabled': 'Boolean value is: True',
        'weights': 'Double values are: [1.0, 2.0]',
        'joints': "String values are: ['joint1', 'joint2']",
    }
    results = ptsmc_all(*[['param', 'get', NODE, name] for name in expected])
    for line, result in zip(expected.values(), results):
        assert result == Result(0, line + '\n', '')


def test_param_set_coerces_int_to_double() -> None:
    scalar, array = ptsmc_all(
        ['param', 'set', NODE, 'gain', '5'], ['param', 'set', NODE, 'offsets', '[1, 2]'])
    assert scalar == Result(0, 'Set parameter successful\n', '')
    assert array == Result(0, 'Set parameter successful\n', '')
    scalar, array = ptsmc_all(['param', 'get', NODE, 'gain'], ['param', 'get', NODE, 'offsets'])
    assert scalar.stdout == 'Double value is: 5.0\n'
    assert array.stdout == 'Double values are: [1.0, 2.0]\n'


def test_param_set_rejected() -> None:
    by_callback, out_of_range, read_only = ptsmc_all(
        ['param', 'set', NODE, 'count', '-1'], ['param', 'set', NODE, 'gain', '11.5'],
        ['param', 'set', NODE, 'frame', 'map'])
    assert_one_line_error(by_callback, 'Setting parameter failed: count must be >= 0')
    for result in (out_of_range, read_only):
        assert result.returncode != 0 and result.stdout == ''
        assert re.fullmatch(r'Setting parameter failed: .+\n', result.stderr)
    assert 'range' in out_of_range.stderr
    assert 'read-only' in read_only.stderr


def test_param_describe() -> None:
    result = ptsmc('param', 'describe', NODE, 'gain', 'frame')
    assert result == Result(0, '\n'.join([
        'Parameter name: gain',
        '  Type: double',
        '  Description: Proportional gain',
        '  Constraints:',
        '    Min value: 0.0',
        '    Max value: 10.0',
        'Parameter name: frame',
        '  Type: string',
        '  Description: Frame of reference',
        '  Constraints:',
        '    Read only: true',
    ]) + '\n', '')


def test_param_dump_is_yaml() -> None:
    result = ptsmc('param', 'dump', 'cli_test_node')
    assert result.returncode == 0, result.stderr
    parameters = yaml.safe_load(result.stdout)[NODE]['ros__parameters']
    assert parameters['frame'] == 'base_link'
    assert parameters['count'] == 3
    assert parameters['limits'] == {'upper': 2.5}
    assert parameters['joints'] == ['joint1', 'joint2']
    assert isinstance(parameters['gain'], float)


def test_param_load(tmp_path: Path) -> None:
    path = tmp_path / 'params.yaml'
    path.write_text('cli_test_node:\n  ros__parameters:\n    gain: 4\n    offsets: [5, 6]\n')
    result = ptsmc('param', 'load', NODE, str(path))
    assert result == Result(
        0, 'Set parameter gain successful\nSet parameter offsets successful\n', '')
    assert ptsmc('param', 'get', NODE, 'gain').stdout == 'Double value is: 4.0\n'


def test_unknown_node_param_or_topic_fails_with_one_line() -> None:
    get_node, set_node, get_param, echo = ptsmc_all(
        ['param', 'get', '/no_such_node', 'gain', '--timeout', '1'],
        ['param', 'set', 'no_such_node', 'gain', '1', '--timeout', '1'],
        ['param', 'get', NODE, 'no_such_param'],
        ['topic', 'echo', '/no_such_topic', '--timeout', '1'])
    assert_one_line_error(get_node, 'Node not found')
    assert_one_line_error(set_node, 'Node not found')
    assert_one_line_error(get_param, 'Parameter not set')
    assert_one_line_error(echo, 'Could not determine the type for the passed topic')


def test_topic_and_node_list() -> None:
    topics, nodes = ptsmc_all(['topic', 'list', '-t'], ['node', 'list'])
    assert topics.returncode == 0, topics.stderr
    lines = topics.stdout.splitlines()
    assert lines == sorted(lines)
    assert '/joint_states [sensor_msgs/msg/JointState]' in lines
    assert '/effort_controller/commands [std_msgs/msg/Float64MultiArray]' in lines
    assert nodes.returncode == 0, nodes.stderr
    assert NODE in nodes.stdout.splitlines()


def test_topic_echo() -> None:
    full, name, frame, csv, array, bad_field = ptsmc_all(
        ['topic', 'echo', '/joint_states', '--once'],
        ['topic', 'echo', 'joint_states', '--once', '--field', 'name'],
        ['topic', 'echo', '/joint_states', '--once', '--field', 'header.frame_id'],
        ['topic', 'echo', '/joint_states', '--once', '--csv'],
        ['topic', 'echo', '/effort_controller/commands', '--once'],
        ['topic', 'echo', '/joint_states', '--once', '--field', 'header.nope'])
    assert full.returncode == 0, full.stderr
    assert full.stdout.endswith('\n---\n')
    assert 'name:\n- joint1\n- joint2\nposition:\n- 0.5\n- -0.25\n' in full.stdout
    message = yaml.safe_load(full.stdout[:-len('---\n')])
    assert list(message) == ['header', 'name', 'position', 'velocity', 'effort']
    assert message['header']['frame_id'] == 'world'
    assert message['effort'] == []
    assert name == Result(0, "['joint1', 'joint2']\n---\n", '')
    assert frame == Result(0, 'world\n---\n', '')
    assert csv.returncode == 0
    assert csv.stdout.endswith(',world,joint1,joint2,0.5,-0.25,0.0,1.0,\n')
    data = yaml.safe_load(array.stdout[:-len('---\n')])['data']
    assert data == [float(i) for i in range(128)] + ['...']
    assert bad_field.returncode != 0 and bad_field.stdout == ''
    assert bad_field.stderr.startswith("Invalid field 'header.nope'")


def test_topic_hz() -> None:
    result = ptsmc('topic', 'hz', '/effort_controller/commands', '--duration', '5')
    assert result.returncode == 0, result.stderr
    rates = re.findall(r'^average rate: (\d+\.\d{3})$', result.stdout, re.MULTILINE)
    assert rates and float(rates[-1]) > 5.0
    assert re.search(r'^\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s window: \d+$',
                     result.stdout, re.MULTILINE)
