"""The paper's grids as one command: a grid file names tasks, regularizers (and LeRobot's own policies,
such as ACT), seeds and settings; the engine runs every cell through the user's own commands
(`collect.scripted`, `lerobot-train`, `lerobot-eval`) on a local pool or on Ray, resumes what was cut off,
and reports the paper's tables and figures.

    python -m point_lerobot.experiments run smoke --out outputs/exp_smoke
    python -m point_lerobot.experiments report outputs/exp_smoke
"""
