import lerobot_egobridge  # noqa: F401  (LeRobot plugin entry point: importing registers the egobridge policy and envs)
