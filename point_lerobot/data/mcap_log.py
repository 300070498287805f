"""The MCAP log a collector appends to as it records: every frame (each camera as a Foxglove
`CompressedImage`, the rest as a `google.protobuf.Struct`) and every episode event (start, keep, discard).

The writer flushes and fsyncs at each keep, so a log cut off by a crash still holds every kept episode;
the reader streams it (mcap's `StreamReader` reads up to a cut) and yields the kept episodes.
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
from mcap.exceptions import EndOfFile, InvalidMagic
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from mcap_protobuf.schema import register_schema

from point_lerobot.data.errors import DataError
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
        self._writer.add_metadata(HEADER, {"json": json.dumps(header)})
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
    """What reading a log found; `damage` says where and why reading stopped early, if it did."""

    path: Path
    header: dict = field(default_factory=dict)
    kept: int = 0
    discarded: int = 0
    incomplete: int = 0
    damage: str | None = None


def _decode_image(data: bytes) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise DecodeError("an image in the log is not a readable PNG")
    return np.ascontiguousarray(image[..., ::-1])


def _records(path: Path, report: LogReport) -> Iterator:
    """Every record up to the end, a cut or the first damaged byte (the reason goes into `report.damage`)."""
    with open(path, "rb") as f:
        reader = StreamReader(f, validate_crcs=True)
        try:
            yield from reader.records
        except InvalidMagic:
            raise DataError(f"{path} is not an MCAP file (bad magic bytes)") from None
        except EndOfFile:
            report.damage = f"{path} ends early at byte {f.tell()} (cut off while recording?)"
        except Exception as e:  # CRC mismatch, bad opcode, zstd or struct errors: all mean damage here
            report.damage = f"{path} is corrupt near byte {f.tell()}: {type(e).__name__}: {e}"


def read_log(path: str | Path, report: LogReport | None = None) -> Iterator[LoggedEpisode]:
    """Yields the kept episodes of a log in order, reading it as a stream; fills `report` as it goes."""
    path = Path(path)
    report = report if report is not None else LogReport(path)
    if not path.is_file():
        raise DataError(f"MCAP log {path} does not exist")
    if path.stat().st_size == 0:
        raise DataError(f"MCAP log {path} is empty")
    topics: dict[int, str] = {}
    schemas: dict[int, str] = {}
    episode: LoggedEpisode | None = None
    images: dict[str, np.ndarray] = {}
    try:
        for record in _records(path, report):
            if isinstance(record, Metadata) and record.name == HEADER:
                report.header = json.loads(record.metadata["json"])
            elif isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                topic = topics[record.channel_id]
                if topic.startswith("/camera/"):
                    msg = CompressedImage.FromString(record.data)
                    images[msg.frame_id] = _decode_image(msg.data)
                    continue
                values = MessageToDict(Struct.FromString(record.data))
                if topic == FRAME_TOPIC and episode is not None and int(values["episode"]) == episode.episode:
                    if int(values["frame_index"]) != len(episode.frames):
                        raise DecodeError(
                            f"frame {values['frame_index']} of episode {episode.episode} out of order"
                        )
                    episode.frames.append(_frame(values, images))
                    images = {}
                elif topic == EPISODE_TOPIC:
                    kind, number = values["event"], int(values["episode"])
                    if kind == START:
                        report.incomplete += episode is not None
                        episode = LoggedEpisode(number, int(values["seed"]), [])
                    elif episode is not None and number == episode.episode:
                        if kind == KEEP:
                            report.kept += 1
                            yield episode
                        else:
                            report.discarded += 1
                        episode = None
    except (DecodeError, KeyError, ValueError) as e:
        report.damage = f"{path} holds a record that does not decode: {type(e).__name__}: {e}"
    report.incomplete += episode is not None
    if not report.header:
        raise DataError(f"{path} has no '{HEADER}' header; it was not written by a POINT-LeRobot collector")


def _frame(values: dict, images: dict[str, np.ndarray]) -> Frame:
    return Frame(
        images=images,
        state=np.asarray(values["state"], dtype=np.float32),
        action=int(values["action"]),
        executed_action=int(values["executed_action"]),
        score=float(values["score"]),
        success=bool(values["success"]),
    )
