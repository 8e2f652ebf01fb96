# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ament_python package setup: `colcon build` with ROS 2 Jazzy, or `pip install` without ROS."""
from glob import glob

from setuptools import find_packages, setup


PACKAGE = 'softfinger_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench', 'bench.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml', 'README.md']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.rviz')
         + glob('config/*.foxglove.json')),
        (f'share/{PACKAGE}/config/dask', glob('config/dask/*.yaml')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.py')),
        (f'share/{PACKAGE}/urdf', glob('urdf/*.urdf')),
        (f'share/{PACKAGE}/urdf/meshes', glob('urdf/meshes/*.stl')),
        (f'share/{PACKAGE}/msg_schemas', glob('msg_schemas/*.msg')),
        (f'share/{PACKAGE}/bags', glob('bags/*.mcap')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='softfinger_ros developers',
    maintainer_email='dev@softfinger.invalid',
    description='Quasi-static soft-fingertip grasp prediction and stability diagnostics.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'solver_node = softfinger_ros.nodes.console_scripts:solver_node',
            'stability_node = softfinger_ros.nodes.console_scripts:stability_node',
            'manipulation_node = softfinger_ros.nodes.console_scripts:manipulation_node',
            'gripper_sim = softfinger_ros.nodes.console_scripts:gripper_sim',
            'softfinger = softfinger_ros.tools.cli:main',
        ],
        'ros2cli.command': [        # ros2 softfinger <verb>, where ros2cli is installed
            'softfinger = softfinger_ros.tools.ros2_command:SoftfingerCommand',
        ],
    },
)
