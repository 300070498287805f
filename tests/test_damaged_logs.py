"""Damaged MCAP logs: a damaged chunk costs only its own episodes, every intact one after it is converted
and the loss is named (exit 1); files that are no log say what they are; convert writes nothing when a
log cannot be read and never writes an episode twice."""

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from mcap.reader import make_reader

from collect._cli import run
from collect.convert import main as convert_main
from point_lerobot.data.mcap_log import DISCARD, KEEP, START, LogReport, McapLogWriter, read_log
from point_lerobot.data.mcap_scan import MAGIC
from point_lerobot.data.schema import Frame, Schema

SCHEMA = Schema(("top",), False, (16, 16, 3), ("x", "y"))
EPISODES, FRAMES, DISCARDED = 6, 3, 4
SEEDS = [500 + e for e in range(EPISODES) if e != DISCARDED]


def write_log(path) -> list[tuple[int, int]]:
    """A finished log of 6 episodes (episode 4 discarded), one chunk each; returns (offset, length) of
    every chunk."""
    header = {"fps": 8, "task": "t", "robot_type": "r", "schema": SCHEMA.to_dict()}
    log = McapLogWriter(path, header)
    rng = np.random.default_rng(0)
    for e in range(EPISODES):
        log.event(START, e, seed=500 + e)
        for i in range(FRAMES):
            image = rng.integers(0, 256, (16, 16, 3), dtype=np.uint8)
            log.frame(e, i, Frame({"top": image}, np.array([e, i], np.float32), 1, 1, 0.0, False))
        log.event(DISCARD if e == DISCARDED else KEEP, e)
    log.close()
    with open(path, "rb") as f:
        return [(c.chunk_start_offset, c.chunk_length) for c in make_reader(f).get_summary().chunk_indexes]


def convert(*argv) -> int:
    return run(convert_main, [str(a) for a in argv])


def dataset_seeds(root) -> list[int]:
    ds = LeRobotDataset("local/r", root=root, video_backend="pyav")
    seeds = np.asarray(ds.hf_dataset.with_format("numpy")["episode_seed"]).reshape(-1)
    return [int(s) for s in dict.fromkeys(seeds)]


@pytest.mark.parametrize(
    "chunk, where",
    [(0, "data"), (2, "data"), (2, "length"), (3, "opcode")],
    ids=["first chunk (its channel records)", "middle chunk", "a chunk's length", "a chunk's opcode"],
)
def test_one_damaged_chunk_costs_only_its_episode(tmp_path, capsys, chunk, where):
    log = tmp_path / "run.mcap"
    chunks = write_log(log)
    start, length = chunks[chunk]
    data = bytearray(log.read_bytes())
    data[{"data": start + length // 2, "length": start + 3, "opcode": start}[where]] ^= 0xFF
    log.write_bytes(bytes(data))

    assert convert(log, "--root", tmp_path / "out") == 1
    captured = capsys.readouterr()
    assert dataset_seeds(tmp_path / "out") == [s for s in SEEDS if s != 500 + chunk]
    assert "Traceback" not in captured.err
    assert f"is damaged at bytes {start}-" in captured.err
    assert f"lost to damage: log episodes [{chunk}]" in captured.err
    assert f"wrote {len(SEEDS) - 1} episodes" in captured.out


@pytest.mark.parametrize("half", [1, 2], ids=["first half", "second half"])
def test_an_episode_partly_in_a_damaged_chunk_is_lost_never_half_written(tmp_path, half):
    """A flush in the middle of an episode (as mcap does when a chunk passes 1 MB) splits it over two
    chunks; damage to either loses the whole episode."""
    log = tmp_path / "run.mcap"
    writer = McapLogWriter(log, {"fps": 8, "task": "t", "robot_type": "r", "schema": SCHEMA.to_dict()})
    frame = Frame({"top": np.zeros((16, 16, 3), np.uint8)}, np.zeros(2, np.float32), 1, 1, 0.0, False)
    for e in range(3):
        writer.event(START, e, seed=500 + e)
        for i in range(4):
            writer.frame(e, i, frame)
            if e == 1 and i == 1:
                writer._sync()  # the episode's first two frames end one chunk, the rest start the next
        writer.event(KEEP, e)
    writer.close()
    with open(log, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[half]  # chunks 1 and 2 hold episode 1
    start, length = chunk.chunk_start_offset, chunk.chunk_length
    data = bytearray(log.read_bytes())
    data[start + length // 2] ^= 0xFF
    log.write_bytes(bytes(data))
    report = LogReport(log)
    assert [(e.seed, len(e.frames)) for e in read_log(log, report)] == [(500, 4), (502, 4)]
    assert report.lost == [1] and report.corrupt and report.kept == 2


def test_a_cut_log_is_not_damage(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    chunks = write_log(log)
    log.write_bytes(log.read_bytes()[: chunks[3][0] + 40])  # killed while writing episode 3
    assert convert(log, "--root", tmp_path / "out") == 0
    assert dataset_seeds(tmp_path / "out") == SEEDS[:3]
    assert "ends early at byte" in capsys.readouterr().err


@pytest.mark.parametrize(
    "make, says",
    [
        (lambda p: p.mkdir(), "is a directory, not an MCAP log"),
        (lambda p: p.write_bytes(b""), "is empty: the collector was killed before writing its first frame"),
        (lambda p: p.write_bytes(MAGIC[:5]), "ends before its header: the collector was killed before"),
        (lambda p: p.write_bytes(MAGIC + b"\x01" + bytes(10)), "ends before its header: the collector"),
    ],
    ids=["directory", "empty", "cut in the magic", "cut in the first record"],
)
def test_a_file_that_is_no_log_says_what_it_is(tmp_path, capsys, make, says):
    make(tmp_path / "x.mcap")
    assert convert(tmp_path / "x.mcap", "--root", tmp_path / "out") == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and len(err.splitlines()) == 1 and says in err
    assert not (tmp_path / "out").exists()


def test_a_bad_second_log_writes_nothing(tmp_path, capsys):
    write_log(tmp_path / "good.mcap")
    (tmp_path / "bad.mcap").write_bytes(b"")
    assert convert(tmp_path / "good.mcap", tmp_path / "bad.mcap", "--root", tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert "bad.mcap is empty" in err and not (tmp_path / "out").exists()


def test_converting_a_log_again_skips_the_episodes_already_there(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    write_log(log)
    assert convert(log, log, "--root", tmp_path / "out") == 0
    assert (
        f"skipped {len(SEEDS)} episodes whose episode seed is already in the dataset"
        in capsys.readouterr().out
    )
    assert convert(log, "--root", tmp_path / "out", "--resume") == 0
    assert "nothing new" in capsys.readouterr().out
    assert dataset_seeds(tmp_path / "out") == SEEDS
