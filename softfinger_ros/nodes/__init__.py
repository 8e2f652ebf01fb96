"""ROS 2 front ends of the core: solver_node, stability_node, manipulation_node, gripper_sim, and their
node-free helpers.

Everything a node does besides talking to the middleware lives in functions and classes that take
plain core objects and messages and need no node or context, so the offline bag processing can
produce exactly the same outputs:

- :mod:`.messages`: ``solver_outputs`` (GraspState -> PoseStamped / JointState / Float64), stamps,
  quaternions, the solver's status message;
- :mod:`.pipeline`: ``JointMapping``, ``SolverPipeline`` (JointState in -> state, outputs, counters,
  episodes) and ``StateJoiner`` (solver outputs joined back into the exact GraspState by stamp);
- :mod:`.diagnostics`: REP-107 levels, ``TaskReport``, ``DiagnosticTask`` and ``DiagnosticUpdater``
  (the useful part of diagnostic_updater: named tasks, rate limits, timing, STALE);
- :mod:`.tasks`: the energy-well and solver statuses (``energy_well_status``, ...);
- :mod:`.stability_tasks`: the four stability-index statuses (``stability_family_tasks``);
- :mod:`.parameters`: parameter descriptors, defaults and validation shared by both nodes;
- :mod:`.runtime`: what every node's console script shares: arguments, start-up errors in one
  line, SIGINT/SIGTERM as a clean stop, spinning;
- :mod:`.manipulation_node` and :mod:`.gripper_sim`: orientation / force goals to a
  JointTrajectory (:mod:`softfinger_ros.manipulation`), and a stand-in driver that executes it;
  :mod:`.manipulation_demo` runs the loop for the main job.
"""
