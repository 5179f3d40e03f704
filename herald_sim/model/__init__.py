"""Pure physics of the Herald of Free Enterprise capsize model (numpy only, no ROS)."""
