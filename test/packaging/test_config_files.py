"""Every file in config/ is a ROS 2 parameter file that rcl itself parses."""

from pathlib import Path

import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

CONFIG = Path(__file__).resolve().parents[2] / 'config'


@pytest.mark.parametrize('path', sorted(CONFIG.glob('*.yaml')), ids=lambda p: p.name)
def test_rcl_parses_parameter_file(path, ros_domain):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain, args=['--ros-args', '--params-file', str(path)])
    try:
        node = Node('config_check', context=context, automatically_declare_parameters_from_overrides=True)
        params = node.get_parameters_by_prefix('')
        assert len(params) > 20
        # The physical description is all doubles (a missing decimal point would make an integer).
        for name, param in params.items():
            if name.endswith(('_m', '_kg', '_n_m', '_n_m2', '_kg_m', '_s', '_v', '_hz', '_rad_s', '_m_s2',
                              '_n_s_m', '_weights', '_weight')) and name != 'controller.terminal_weight':
                assert param.type_ in (Parameter.Type.DOUBLE, Parameter.Type.DOUBLE_ARRAY), (name, param.type_)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
