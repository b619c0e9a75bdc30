"""From a goal text to a subgoal: location matching, reasoning on M_2D, answer -> 3D point."""
