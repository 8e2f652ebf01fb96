# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
urdf/softfinger_gripper.urdf is the gripper of the params file and of the model.

Its forward kinematics, for driver positions across the joint limits, put the fingertip frames
where ``TwoFingerGripper.fingertip_centres`` puts the fingertip centres for the angles the
params file's joint mapping gives (finger length, spacing, the joints' axes and signs), their z
axes along the fingertips' axes towards the object; the joints are named as in the params file,
the root is ``frame_id``, the fingertips are hemispheres of ``fingertip_radius`` (a closed unit
hemisphere mesh, scaled) and the limits are ``min_angle`` / ``max_angle`` in driver positions.
"""
import itertools
import math
from pathlib import Path
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from softfinger_ros import contract
from softfinger_ros.logic import parameter_specs
from softfinger_ros.logic.node_configs import SolverConfig
from softfinger_ros.logic.params_file import node_values, read_params_file


ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / 'urdf' / 'softfinger_gripper.urdf'
MESH = ROOT / 'urdf' / 'meshes' / 'hemisphere.stl'
YAML = ROOT / 'config' / 'softfinger.yaml'


def _floats(text, default='0 0 0'):
    return np.array([float(v) for v in (text or default).split()])


def _rotation(rpy):
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _about(axis, angle):
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


class Robot:
    def __init__(self, path):
        self.root = ElementTree.parse(path).getroot()
        self.links = {link.get('name'): link for link in self.root.iter('link')}
        self.joints = {joint.get('name'): joint for joint in self.root.iter('joint')}
        self.origins, self.axes = {}, {}
        for name, joint in self.joints.items():
            origin, axis = joint.find('origin'), joint.find('axis')
            self.origins[name] = (_floats(origin.get('xyz') if origin is not None else None),
                                  _floats(origin.get('rpy') if origin is not None else None))
            self.axes[name] = _floats(axis.get('xyz') if axis is not None else None, '1 0 0')
        self.parent_joint = {j.find('child').get('link'): j for j in self.joints.values()}

    def roots(self):
        return [name for name in self.links if name not in self.parent_joint]

    def pose(self, link, positions):
        """Return (R, p) of ``link`` in the root frame for joint ``positions`` by name."""
        rotation, position = np.eye(3), np.zeros(3)
        chain = []
        while link in self.parent_joint:
            joint = self.parent_joint[link]
            chain.append(joint)
            link = joint.find('parent').get('link')
        for joint in reversed(chain):
            name = joint.get('name')
            xyz, rpy = self.origins[name]
            position = position + rotation @ xyz
            rotation = rotation @ _rotation(rpy)
            if joint.get('type') != 'fixed':
                rotation = rotation @ _about(self.axes[name], positions[name])
        return rotation, position


@pytest.fixture(scope='module')
def model():
    values = node_values(read_params_file(YAML), f'/{contract.SOLVER_NODE}',
                         parameter_specs.SOLVER_PARAMETERS)
    config = SolverConfig.from_values(values)
    (gripper, mapping), frame_id = config.model, config.frame_id
    return gripper, mapping, frame_id


def test_the_tree_is_the_params_files_gripper(model):
    gripper, mapping, frame_id = model
    robot = Robot(URDF)
    assert robot.roots() == [frame_id]
    movable = {name: j for name, j in robot.joints.items() if j.get('type') != 'fixed'}
    assert set(movable) == {mapping.right_joint, mapping.left_joint}
    assert {j.get('type') for j in movable.values()} == {'revolute'}
    for index, side in enumerate(('right', 'left')):
        joint = movable[getattr(mapping, f'{side}_joint')]
        assert joint.find('child').get('link') == f'{side}_finger'
        assert robot.parent_joint[f'{side}_fingertip'].find('parent').get('link') == (
            f'{side}_finger')
        # drawn as the unit hemisphere scaled by a, colliding as its sphere
        (mesh,) = robot.links[f'{side}_fingertip'].findall('visual/geometry/mesh')
        assert mesh.get('filename') == f'package://softfinger_ros/urdf/meshes/{MESH.name}'
        assert list(_floats(mesh.get('scale'))) == 3 * [gripper.fingertip.radius]
        (sphere,) = robot.links[f'{side}_fingertip'].findall('collision/geometry/sphere')
        assert float(sphere.get('radius')) == gripper.fingertip.radius
        # the limits are the accepted closing angles, in the driver's positions
        limit = joint.find('limit')
        ends = sorted(mapping.positions(a, a)[index] for a in (mapping.min_angle,
                                                               mapping.max_angle))
        assert (float(limit.get('lower')), float(limit.get('upper'))) == pytest.approx(
            ends, abs=1e-15), side


def test_forward_kinematics_put_the_fingertips_where_the_model_does(model):
    gripper, mapping, _ = model
    robot = Robot(URDF)
    grid = np.linspace(mapping.min_angle, mapping.max_angle, 9)
    for theta_r, theta_l in itertools.product(grid, grid):
        positions = dict(zip((mapping.right_joint, mapping.left_joint),
                             mapping.positions(theta_r, theta_l)))
        msg = JointState(name=list(positions), position=list(positions.values()))
        angles = mapping.angles(msg)            # the driver positions as solver_node reads them
        assert angles == pytest.approx((theta_r, theta_l), abs=1e-12)
        centres = gripper.fingertip_centres(*angles)
        for side, centre, axis in (
                ('right', centres[0], math.pi + angles[0]),
                ('left', centres[1], -angles[1])):
            rotation, position = robot.pose(f'{side}_fingertip', positions)
            assert position == pytest.approx([*centre, 0.0], abs=1e-12), (side, angles)
            # the fingertip's frame is the model's: z along its axis, towards the object
            assert rotation[:, 2] == pytest.approx([math.cos(axis), math.sin(axis), 0.0],
                                                   abs=1e-12), (side, angles)
            assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-12)
    # and the fingers' lengths and spacing as the model has them, at zero
    _, left = robot.pose('left_finger', dict.fromkeys(positions, 0.0))
    assert left == pytest.approx([0.0, 0.0, 0.0], abs=1e-15)
    _, right = robot.pose('right_finger', dict.fromkeys(positions, 0.0))
    assert right == pytest.approx([gripper.finger_spacing, 0.0, 0.0], abs=1e-15)
    _, tip = robot.pose('left_fingertip', dict.fromkeys(positions, 0.0))
    assert tip == pytest.approx([0.0, gripper.finger_length, 0.0], abs=1e-15)


def test_the_fingertip_mesh_is_a_closed_unit_hemisphere():
    """Flat base on z = 0, dome to z = 1 on the unit sphere, every edge shared by two facets."""
    text = MESH.read_text()
    vertices = np.array([[float(v) for v in line.split()[1:]] for line in text.splitlines()
                         if line.strip().startswith('vertex')]).reshape(-1, 3, 3)
    normals = np.array([[float(v) for v in line.split()[2:]] for line in text.splitlines()
                        if line.startswith('facet normal')])
    assert len(vertices) == len(normals) > 100
    points = vertices.reshape(-1, 3)
    radius = np.linalg.norm(points, axis=1)
    dome = points[:, 2] > 1e-12
    assert np.all(points[:, 2] >= 0.0) and points[:, 2].max() == 1.0
    assert np.allclose(radius[dome], 1.0, atol=1e-9)
    rim = ~dome & (radius > 1e-12)
    assert np.allclose(radius[rim], 1.0, atol=1e-9)
    # facets wound outward: the normal points away from the solid's inside (0, 0, 0.25)
    centroids = vertices.mean(axis=1)
    assert np.all(np.einsum('ij,ij->i', normals, centroids - [0.0, 0.0, 0.25]) > 0.0)
    edges = {}
    for facet in np.round(vertices, 9):
        for a, b in ((0, 1), (1, 2), (2, 0)):
            key = (tuple(facet[a]), tuple(facet[b]))
            edges[key] = edges.get(key, 0) + 1
    assert all(edges.get((b, a)) == 1 for a, b in edges) and set(edges.values()) == {1}
