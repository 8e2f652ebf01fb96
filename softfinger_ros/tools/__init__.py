# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The command-line tools: ``softfinger`` (:mod:`.cli`) and the main job (:mod:`.demo`).

The offline tools (:mod:`.make_bag`, :mod:`.info`, :mod:`.process`, :mod:`.plot`,
:mod:`.animate`, :mod:`.fingertip_figure`, :mod:`.stability_figures`, and ``fit`` and ``compare``:
:mod:`.calibrate`, :mod:`.recording`, :mod:`.calibration_plots`, :mod:`.synthetic_recording`)
never load rclpy; ``play``, ``record`` and the demo use :mod:`softfinger_ros.nodes`.
"""
