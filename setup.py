"""ament_python setup for robolab_ros (ros2/demos layout); also a plain pip package."""

import runpy
from glob import glob

from setuptools import find_packages, setup

package_name = 'robolab_ros'

# Executables: the robolab CLI and one console script per node, so that inside a ROS
# install `ros2 run robolab_ros NODE` works as `robolab run NODE` does here.
NODES = runpy.run_path('robolab_ros/nodes/registry.py')['NODES']

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(include=['robolab_ros', 'robolab_ros.*', 'sim_nodes', 'sim_nodes.*']),
    package_data={'robolab_ros': ['manipulator/urdf/*.urdf']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')
         + glob('config/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='robolab_ros developers',
    maintainer_email='robolab@example.com',
    description='Robotics-control course as ROS 2 Jazzy nodes with PyBullet plants.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['robolab = robolab_ros.cli:main']
        + [f'{name} = {target}' for name, target in NODES.items()],
    },
)
