"""Parameter tables of the plants, apart from the plant code so that the launcher can check
``--set`` names and values without loading the physics engine (importing pybullet prints a
banner and takes time)."""

from robolab_ros.nodes.params import Param, finite_list, non_negative, one_of, positive
from robolab_ros.robots import IIWA_JOINTS

MANIPULATOR_PLANT = {
    'robot_description': Param('iiwa', "URDF to load: 'iiwa', 'planar_2dof' or a file path"),
    'joints': Param(list(IIWA_JOINTS), 'joint names; order of /joint_states and commands'),
    'initial_positions': Param([0.0, 0.6, 0.0, -1.3, 0.0, 0.8, 0.0],
                               'start configuration, rad (a bent ready pose)', finite_list()),
    'time_step': Param(0.001, 'physics step, s of sim time', positive),
    'publish_rate': Param(500.0, '/joint_states rate, Hz of sim time', positive),
    'real_time_factor': Param(1.0, 'sim seconds per wall second; 0 = as fast as possible',
                              non_negative),
    'command_interface': Param('position', 'which command topic the plant obeys',
                               one_of('position', 'velocity', 'effort')),
    'command_timeout': Param(0.5, 's of sim time without a valid command before holding',
                             positive),
    'position_gain': Param(0.3, "PyBullet motor positionGain (position/velocity/hold modes)",
                           positive),
    'velocity_gain': Param(1.0, 'PyBullet motor velocityGain', positive),
    'hold_kp': Param(100.0, 'effort-mode hold stiffness, 1/s^2 (times the mass matrix)',
                     positive),
    'hold_kd': Param(20.0, 'effort-mode hold damping, 1/s (times the mass matrix)',
                     non_negative),
}
