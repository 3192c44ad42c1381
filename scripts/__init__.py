"""The repository's Python tools that import each other or the training package run as modules from
the repository's root: python3 -m scripts.NAME (the ROS nodes here are started by rosrun as files)."""
