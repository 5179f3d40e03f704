"""ROS 2 nodes of herald_sim: the simulator, the scenario player and the bag recorder."""
