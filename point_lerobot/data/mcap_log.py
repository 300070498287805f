"""The MCAP log a collector appends to as it records: every frame (each camera as a Foxglove
`CompressedImage`, the rest as a `google.protobuf.Struct`) and every episode event (start, keep, discard).

The writer flushes and fsyncs at each keep, so a log cut off by a crash still holds every kept episode;
the reader yields the kept episodes, reading past a damaged chunk (`mcap_scan`) and reporting the
episodes the damage cost.
"""

import json
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from google.protobuf.json_format import MessageToDict
from google.protobuf.message import DecodeError
from google.protobuf.struct_pb2 import Struct
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.records import Channel, Message, Metadata
from mcap.writer import Writer
from mcap_protobuf.schema import register_schema

from point_lerobot.data.errors import DataError
from point_lerobot.data.mcap_scan import MAGIC, Gap, scan
from point_lerobot.data.schema import Frame

HEADER = "point_lerobot"
"""Name of the MCAP metadata record that holds the log's header (env, task, fps, schema)."""
FRAME_TOPIC, EPISODE_TOPIC = "/frame", "/episode"
START, KEEP, DISCARD = "start", "keep", "discard"


def camera_topic(camera: str) -> str:
    return f"/camera/{camera}"


def _struct(values: dict) -> Struct:
    s = Struct()
    s.update(values)
    return s


class McapLogWriter:
    """Appends frames and episode events to a new MCAP file; `header` describes the recording."""

    def __init__(self, path: str | Path, header: dict):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._file = open(self.path, "xb")  # never overwrite a log
        except FileExistsError:
            raise DataError(f"MCAP log {self.path} already exists; choose another --mcap folder") from None
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="point_lerobot")
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._period_ns = int(1e9 / header["fps"])
        self._t0, self._ticks = time.time_ns(), 0
        # Channels are defined inside the first chunk; their ids also go into the header (outside any
        # chunk), so a reader can still place every message when that first chunk is damaged.
        cameras = header.get("schema", {}).get("cameras", ())
        self._channel(EPISODE_TOPIC, Struct)
        for camera in cameras:
            self._channel(camera_topic(camera), CompressedImage)
        self._channel(FRAME_TOPIC, Struct)
        channels = {"channels": dict(self._channels)}
        self._writer.add_metadata(HEADER, {"json": json.dumps({**header, **channels})})
        self._sync()

    def _channel(self, topic: str, message_class: type) -> int:
        if topic not in self._channels:
            name = message_class.DESCRIPTOR.full_name
            if name not in self._schemas:
                self._schemas[name] = register_schema(self._writer, message_class)
            self._channels[topic] = self._writer.register_channel(topic, "protobuf", self._schemas[name])
        return self._channels[topic]

    def _write(self, topic: str, message, log_time: int) -> None:
        channel = self._channel(topic, type(message))
        self._writer.add_message(
            channel, log_time, message.SerializeToString(), log_time, sequence=self._ticks
        )

    def _now(self) -> int:
        """Log time advances one frame period per frame, so Foxglove plays a log back at the env's rate."""
        return self._t0 + self._ticks * self._period_ns

    def _sync(self) -> None:
        self._writer.flush()
        os.fsync(self._file.fileno())

    def event(self, kind: str, episode: int, **fields) -> None:
        self._write(EPISODE_TOPIC, _struct({"event": kind, "episode": episode, **fields}), self._now())
        if kind != START:
            self._sync()

    def frame(self, episode: int, index: int, frame: Frame) -> None:
        t = self._now()
        stamp = Timestamp(seconds=t // 1_000_000_000, nanos=t % 1_000_000_000)
        for camera, image in frame.images.items():
            ok, png = cv2.imencode(
                ".png", np.ascontiguousarray(image[..., ::-1]), [cv2.IMWRITE_PNG_COMPRESSION, 1]
            )
            assert ok, "OpenCV failed to encode a PNG"
            msg = CompressedImage(timestamp=stamp, frame_id=camera, data=png.tobytes(), format="png")
            self._write(camera_topic(camera), msg, t)
        values = {
            "episode": episode,
            "frame_index": index,
            "action": frame.action,
            "executed_action": frame.executed_action,
            "state": [float(v) for v in frame.state],
            "score": float(frame.score),
            "success": bool(frame.success),
        }
        self._write(FRAME_TOPIC, _struct(values), t)
        self._ticks += 1

    def close(self) -> None:
        if self._file.closed:
            return
        self._writer.finish()
        self._sync()
        self._file.close()


@dataclass
class LoggedEpisode:
    episode: int
    seed: int
    frames: list[Frame]


@dataclass
class LogReport:
    """What reading a log found: `damage` says where bytes were unreadable, `lost` which of the log's
    episodes that cost (kept ones, or ones whose every record was lost)."""

    path: Path
    header: dict = field(default_factory=dict)
    kept: int = 0
    discarded: int = 0
    incomplete: int = 0
    damage: list[str] = field(default_factory=list)
    lost: list[int] = field(default_factory=list)
    corrupt: bool = False
    """True when bytes inside the log are damaged, not only cut off at its end."""


NOTHING_TO_RECOVER = "the collector was killed before writing its first frame; nothing to recover"


def read_header(path: str | Path) -> dict:
    """The header a collector writes first; without one, a DataError that says what the file is."""
    path = Path(path)
    if path.is_dir():
        raise DataError(f"{path} is a directory, not an MCAP log")
    if not path.is_file():
        raise DataError(f"MCAP log {path} does not exist")
    with open(path, "rb") as f:
        start = f.read(len(MAGIC))
    if not start:
        raise DataError(f"{path} is empty: {NOTHING_TO_RECOVER}")
    if start != MAGIC[: len(start)]:
        raise DataError(f"{path} is not an MCAP file (bad magic bytes)")
    if len(start) < len(MAGIC):
        raise DataError(f"{path} ends before its header: {NOTHING_TO_RECOVER}")
    for record in scan(path):
        if isinstance(record, Metadata) and record.name == HEADER:
            try:
                return json.loads(record.metadata["json"])
            except (KeyError, ValueError):
                raise DataError(f"{path} has a damaged '{HEADER}' header; the log cannot be read") from None
        if isinstance(record, Gap):
            if record.cut:
                raise DataError(f"{path} ends before its header: {NOTHING_TO_RECOVER}")
            raise DataError(f"{path} is damaged before its header ({record.reason}); the log cannot be read")
        if not isinstance(record, Metadata):
            break  # a chunk's contents: a collector writes its header before any chunk
    raise DataError(f"{path} has no '{HEADER}' header; it was not written by a POINT-LeRobot collector")


def _decode_image(data: bytes) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise DecodeError("an image in the log is not a readable PNG")
    return np.ascontiguousarray(image[..., ::-1])


def _frame(values: dict, images: dict[str, np.ndarray]) -> Frame:
    return Frame(
        images=images,
        state=np.asarray(values["state"], dtype=np.float32),
        action=int(values["action"]),
        executed_action=int(values["executed_action"]),
        score=float(values["score"]),
        success=bool(values["success"]),
    )


class _Replay:
    """Rebuilds episodes from the log's messages in order; damage breaks the episodes it touches, and a
    broken episode is never yielded, only counted."""

    def __init__(self, report: LogReport):
        self.report = report
        self.cameras = set(report.header.get("schema", {}).get("cameras", ()))
        self.topics = {int(i): topic for topic, i in report.header.get("channels", {}).items()}
        self.episode: LoggedEpisode | None = None
        self.images: dict[str, np.ndarray] = {}
        self.last_start = -1
        self.broken: set[int] = set()
        self.discarded: set[int] = set()
        self.unknown: set[int] = set()

    def damaged(self, message: str) -> None:
        self.report.damage.append(message)
        self.report.corrupt = True
        if self.episode is not None:
            self.broken.add(self.episode.episode)
        self.episode, self.images = None, {}

    def message(self, record: Message) -> LoggedEpisode | None:
        topic = self.topics.get(record.channel_id)
        if topic is None:
            if record.channel_id in self.unknown:
                return None
            self.unknown.add(record.channel_id)  # one line per lost channel, not one per message
            raise DecodeError(f"messages on channel {record.channel_id}, which the log never defines")
        if topic.startswith("/camera/"):
            msg = CompressedImage.FromString(record.data)
            self.images[msg.frame_id] = _decode_image(msg.data)
            return None
        values = MessageToDict(Struct.FromString(record.data))
        if topic == FRAME_TOPIC:
            self._frame(values)
        elif topic == EPISODE_TOPIC:
            return self._event(values["event"], int(values["episode"]), values)
        return None

    def _frame(self, values: dict) -> None:
        number, index = int(values["episode"]), int(values["frame_index"])
        if self.episode is None or number != self.episode.episode:
            self.broken.add(number)  # its start was lost
            self.images = {}
            return
        if index != len(self.episode.frames):
            raise DecodeError(f"frame {index} of episode {number} out of order")
        missing = self.cameras - set(self.images)
        if missing:
            raise DecodeError(f"frame {index} of episode {number} has no image from {sorted(missing)}")
        self.episode.frames.append(_frame(values, self.images))
        self.images = {}

    def _event(self, kind: str, number: int, values: dict) -> LoggedEpisode | None:
        report = self.report
        if kind == START:
            report.incomplete += self.episode is not None
            self.broken.update(range(self.last_start + 1, number))  # episodes whose every record was lost
            self.last_start = max(self.last_start, number)
            self.episode, self.images = LoggedEpisode(number, int(values["seed"]), []), {}
            return None
        done, self.episode = self.episode, None
        if kind == DISCARD:
            report.discarded += 1
            self.discarded.add(number)
        elif done is not None and done.episode == number:
            report.kept += 1
            return done
        else:
            self.broken.add(number)  # kept, but its start or frames were lost
        return None

    def finish(self) -> None:
        self.report.incomplete += self.episode is not None
        self.report.lost = sorted(self.broken - self.discarded)


def read_log(path: str | Path, report: LogReport | None = None) -> Iterator[LoggedEpisode]:
    """Yields the intact kept episodes of a log in order, reading past damage; fills `report` as it goes."""
    path = Path(path)
    report = report if report is not None else LogReport(path)
    report.header = read_header(path)
    replay = _Replay(report)
    for record in scan(path):
        if isinstance(record, Gap):
            if record.cut:
                report.damage.append(f"{path} ends early at byte {record.start} (cut off while recording?)")
            else:
                replay.damaged(f"{path} is damaged at bytes {record.start}-{record.end} ({record.reason})")
        elif isinstance(record, Channel):
            replay.topics[record.id] = record.topic
        elif isinstance(record, Message):
            try:
                episode = replay.message(record)
            except (DecodeError, KeyError, ValueError) as e:
                replay.damaged(f"{path} holds a record that does not decode: {type(e).__name__}: {e}")
                continue
            if episode is not None:
                yield episode
    replay.finish()
