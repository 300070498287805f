"""Datasets: LeRobot feature schemas, the episode recorder, MCAP logs, collectors, validation and Hub push."""
