"""Navigation in SignScene-Sim: multi-junction worlds, the simulated robot, episodes and their benchmark.

``config`` holds an episode's configuration (plain data, what the CLI's flags read);
``world`` builds worlds of several junctions with a destination; ``robot`` is the simulated
robot (camera, odometry, motion) behind :class:`signscene.robot.base.Robot`; ``truth`` its
simulator-truth detectors (the ``--oracle`` stages); ``episode`` runs
one sign-following episode with perception from the registry or, for ``--oracle`` stages, from
the simulator; ``bench`` runs many (``navigate-bench``); ``record`` writes an episode's views as
a SiGNgapore scenario; ``plot`` draws the robot's track. This package sits above
:mod:`signscene.robot`; the rest of :mod:`signscene.sim` does not import it.
"""
