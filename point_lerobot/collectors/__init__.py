"""Collection: a world's spec (point_lerobot.envs) feeding storage (point_lerobot.data), by scripted expert or
keyboard. Storage imports no world; the worlds import neither."""
