"""
The run loop, pure Python (no ROS): what is due at each tick of a run, and the offline runner.

``timeline`` hands out a scenario's commands as they fall due, ``loop.RunLoop`` decides
tick by tick what a run publishes, and ``offline.run`` drives both to the end of a run,
recording its trajectory (and, through further sinks, its bag).  The ROS nodes drive the
same ``RunLoop`` and ``Timeline``.
"""
