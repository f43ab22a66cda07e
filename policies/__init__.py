"""lerobot_matt.policies: the matt_diff policy and the baselines as LeRobot policy plugins."""
