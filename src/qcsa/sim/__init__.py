"""The synthetic repetitive environment: library world, LiDAR, routes with revisits, odometry with drift."""
