"""Grasp stability indices (Cutkosky & Wright 1986; Watanabe), ROS-agnostic, SI units."""
