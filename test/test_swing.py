# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The swing sequence generator (paper Sec. V-B and VI) and the Fig. 5 plot."""
import math

import numpy as np
import pytest
from softfinger_ros.core.paper_parameters import paper_gripper
from softfinger_ros.core.swing import swing_sequence
from softfinger_ros.tools.fingertip_figure import plot_fig5


DEG = math.pi / 180


def test_swing_sequence_visits_the_papers_poses_in_order():
    seq = swing_sequence(rate_hz=100.0, swings=3, speed=20 * DEG, hold=0.5)
    assert seq.t[0] == 0.0 and np.all(np.diff(seq.t) > 0)
    np.testing.assert_allclose(np.diff(seq.t)[:-1], 0.01, atol=1e-12)
    # phase 0 parallel, phase 1 both closed by 8 deg, then 20 deg either side: (l, r) poses
    assert np.all(seq.theta_r[seq.phase == 0] == 0) and np.all(seq.theta_l[seq.phase == 0] == 0)
    ends = np.flatnonzero(np.r_[(np.diff(seq.phase) != 0) | (np.diff(seq.swing) != 0), True])
    poses = [(seq.phase[i], round(seq.theta_l[i] / DEG, 9), round(seq.theta_r[i] / DEG, 9))
             for i in ends]
    assert poses == [(0, 0, 0), (1, 8, 8)] + [(2, -12, 28), (3, 28, -12)] * 3
    # the fingers move together: theta_r + theta_l is 16 deg during every swing
    swinging = seq.phase >= 2
    np.testing.assert_allclose(seq.theta_r[swinging] + seq.theta_l[swinging], 16 * DEG, atol=1e-12)
    # duration: 0.5 s hold, 8 deg closing, 20 deg, then 40 deg per later phase, at 20 deg/s
    assert seq.t[-1] == pytest.approx(0.5 + (8 + 20 + 40 * 5) / 20)
    assert np.max(np.abs(np.diff(seq.theta_r))) <= 20 * DEG / 100 + 1e-12


@pytest.mark.parametrize('kwargs', [{'rate_hz': 0.0}, {'rate_hz': float('nan')},
                                    {'swings': 0}, {'speed': -1.0}, {'hold': -0.1}])
def test_swing_sequence_rejects_bad_options(kwargs):
    with pytest.raises(ValueError):
        swing_sequence(**kwargs)


def test_fig5_draws_the_quadrature_of_eq_6(tmp_path, monkeypatch):
    """Each curve is U(d, theta) of an independent quadrature of eq. 6, drawn into a real PNG."""
    import matplotlib.axes
    import matplotlib.image
    from softfinger_ros.core.fingertip import quadrature_energy
    curves, plot = [], matplotlib.axes.Axes.plot

    def spy(self, x, y, *args, **kwargs):
        curves.append((np.asarray(x), np.asarray(y), kwargs.get('label')))
        return plot(self, x, y, *args, **kwargs)
    monkeypatch.setattr(matplotlib.axes.Axes, 'plot', spy)
    tip = paper_gripper().fingertip
    path = plot_fig5(tip, tmp_path / 'sub' / 'fig5.png')
    assert [label for _, _, label in curves] == [f'd = {d:.1f} mm' for d in (2, 4, 6, 8)]
    for (x, y, _), d_mm in zip(curves, (2.0, 4.0, 6.0, 8.0)):
        np.testing.assert_allclose(x, np.linspace(-25.0, 25.0, 201))
        for i in (0, 57, 100, 163, 200):               # -25, -10.75, 0, 15.75, 25 deg
            if np.isfinite(y[i]):                       # [1e-3 N m] on the axis
                assert y[i] == pytest.approx(
                    1e3 * quadrature_energy(tip, d_mm * 1e-3, math.radians(x[i])), rel=1e-6)
        assert np.nanargmin(y) == 100                    # the minimum of Fig. 5 at theta = 0
    image = matplotlib.image.imread(path)
    assert image.shape[:2] == (480, 660)                 # 5.5 x 4.0 in at 120 dpi
    assert float(image[..., :3].std()) > 0.05            # drawn on, not a blank page


def test_fig5_leaves_out_what_the_model_does_not_cover(tmp_path, monkeypatch):
    """A 10 mm fingertip at d = 8 mm holds only for |theta| <= 11.5 deg; d = 12 mm not at all."""
    import matplotlib.axes
    from softfinger_ros.core.fingertip import HemisphericalFingertip
    curves, plot = [], matplotlib.axes.Axes.plot

    def spy(self, x, y, *args, **kwargs):
        curves.append((np.asarray(x), np.asarray(y)))
        return plot(self, x, y, *args, **kwargs)
    monkeypatch.setattr(matplotlib.axes.Axes, 'plot', spy)
    tip = HemisphericalFingertip(0.010, 0.304e6)
    plot_fig5(tip, tmp_path / 'fig5.png', displacements_mm=(2.0, 8.0, 12.0))
    (x2, y2), (x8, y8), (_, y12) = curves
    assert np.all(np.isfinite(y2))                      # max_tilt(2 mm) = 53 deg > 25 deg
    limit = math.degrees(float(tip.max_tilt(0.008)))
    np.testing.assert_array_equal(np.isfinite(y8), np.abs(x8) <= limit)
    assert np.isfinite(y8).any() and not np.isfinite(y8).all()
    assert not np.isfinite(y12).any()
