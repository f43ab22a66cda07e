"""lerobot_matt.dataset_builders: expert planners and the LeRobotDataset builder."""
