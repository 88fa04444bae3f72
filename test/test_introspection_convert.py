"""The message <-> YAML / CSV conversions and parsers of ``robolab topic / param`` (no DDS)."""

import pytest
import yaml
from geometry_msgs.msg import PoseArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from robolab_ros.ros.introspection.convert import (FieldError, get_field, message_to_csv,
                                               message_to_yaml, set_message_fields)
from robolab_ros.ros.introspection.graph import IntrospectionError, is_hidden_name
from robolab_ros.ros.introspection.param import file_parameters, is_builtin, parameters_document
from robolab_ros.ros.introspection.topic import RateMeter, build_message, format_hz, parse_values


def test_yaml_is_block_style_in_msg_field_order():
    msg = JointState(name=['a', 'b'], position=[0.5, -1.0])
    msg.header.stamp.sec = 3
    assert message_to_yaml(msg) == (
        'header:\n  stamp:\n    sec: 3\n    nanosec: 0\n  frame_id: \'\'\n'
        'name:\n- a\n- b\nposition:\n- 0.5\n- -1.0\nvelocity: []\neffort: []\n')


def test_yaml_truncates_long_sequences_and_strings_as_ros2_echo():
    text = message_to_yaml(JointState(position=[0.0] * 5, name=['x' * 6]), truncate_length=3)
    doc = yaml.safe_load(text)
    assert doc['position'] == [0.0, 0.0, 0.0, '...'] and doc['name'] == ['xxx...']
    assert len(yaml.safe_load(message_to_yaml(JointState(position=[0.0] * 5),
                                              truncate_length=None))['position']) == 5


def test_csv_lists_every_leaf_including_nested_message_sequences():
    msg = PoseArray()
    set_message_fields(msg, {'header': {'frame_id': 'odom'}, 'poses': [{'position': {'x': 1}}]})
    assert message_to_csv(msg) == '0,0,odom,1.0,0.0,0.0,0.0,0.0,0.0,1.0'


def test_set_fields_errors_name_the_field_and_both_types():
    with pytest.raises(FieldError, match=r"'header\.stamp\.sec': expected int32, got str 'x'"):
        set_message_fields(JointState(), {'header': {'stamp': {'sec': 'x'}}})
    with pytest.raises(FieldError, match=r"'position\[1\]': expected float64, got str"):
        set_message_fields(JointState(), {'position': [1.0, 'a']})
    with pytest.raises(FieldError, match=r"'nme' is not a field of sensor_msgs/msg/JointState;"
                                         r" its fields: header, name"):
        set_message_fields(JointState(), {'nme': []})
    with pytest.raises(FieldError, match="expected a mapping for std_msgs/msg/Header, got int"):
        set_message_fields(JointState(), {'header': 3})
    with pytest.raises(FieldError, match="expected string, got bool True"):
        set_message_fields(String(), {'data': True})


def test_get_field_walks_sub_messages_and_lists_valid_fields():
    msg = JointState(name=['j'])
    assert get_field(msg, 'header.stamp.sec') == 0 and get_field(msg, 'name') == ['j']
    with pytest.raises(FieldError, match="header has no field 'stmp'; its fields: stamp"):
        get_field(msg, 'header.stmp')


def test_pub_values_parse_errors_are_clear():
    assert parse_values('') == {} and parse_values('{data: 1}') == {'data': 1}
    with pytest.raises(IntrospectionError, match='not valid YAML'):
        parse_values('{data: [1')
    with pytest.raises(IntrospectionError, match='must be a YAML mapping'):
        parse_values('[1, 2]')
    assert build_message('std_msgs/msg/String', '{data: hi}').data == 'hi'
    with pytest.raises(IntrospectionError, match="std_msgs/msg/String: field 'data'"):
        build_message('std_msgs/msg/String', '{data: 1}')


def test_rate_meter_matches_ros2_hz_statistics():
    meter = RateMeter(window=10)
    for i in range(11):
        meter.arrive(i * 0.02)
    rate, dmin, dmax, std, n = meter.stats()
    assert rate == pytest.approx(50.0) and n == 10 and std == pytest.approx(0.0, abs=1e-12)
    assert format_hz(meter.stats()) == ('average rate: 50.000\n'
                                        '\tmin: 0.020s max: 0.020s std dev: 0.00000s window: 10')


def test_parameter_file_sections(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    a: 1\n'
                    'plant:\n  ros__parameters:\n    b: {c: 2.0}\n')
    assert file_parameters(str(path), '/plant') == [('b.c', 2.0)]
    assert file_parameters(str(path), '/plant', use_wildcard=True) == [('a', 1), ('b.c', 2.0)]
    with pytest.raises(IntrospectionError, match="no section for node '/other'; its "
                                                 r"sections: /\*\*, plant"):
        file_parameters(str(path), '/other')
    assert is_builtin('use_sim_time') and is_builtin('qos_overrides./x.depth')
    assert not is_builtin('kp') and is_hidden_name('/a/_action/x') and \
        not is_hidden_name('/a/b')


def test_dump_document_nests_dotted_names():
    doc = parameters_document('/plant', [('gains.kp', [1.0, 2.0]), ('gains.kd', 0.5),
                                         ('mode', 'joint')])
    assert doc == {'plant': {'ros__parameters': {'gains': {'kp': [1.0, 2.0], 'kd': 0.5},
                                                 'mode': 'joint'}}}
    assert list(parameters_document('/arm/plant', [])) == ['/arm/plant']
