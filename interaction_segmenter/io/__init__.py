"""Bags (rosbags), scene / label / result files, message conversion. Depends on core/ only."""
