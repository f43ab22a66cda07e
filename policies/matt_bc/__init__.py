"""The behaviour-cloning baseline ``matt_bc`` (config, policy, processors; LeRobot naming convention)."""
