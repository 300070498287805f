"""Storage: LeRobot feature schemas, the episode recorder, MCAP logs, conversion, validation and Hub push.
It imports no world: the collectors (point_lerobot.collectors) bring one."""
