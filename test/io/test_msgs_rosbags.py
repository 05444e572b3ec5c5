"""The custom types, registered with rosbags from their .msg files, round-trip through MCAP."""

from __future__ import annotations

from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from support.msg_samples import SAMPLES, from_rosbags, to_rosbags

from interaction_segmenter.io.typestore import (
    MSG_PACKAGE,
    custom_message_types,
    project_typestore,
)


def test_every_msg_file_is_registered() -> None:
    names = {name.rsplit("/", 1)[-1] for name in custom_message_types()}
    assert names == set(SAMPLES)
    store = project_typestore()
    for name in SAMPLES:
        assert f"{MSG_PACKAGE}/msg/{name}" in store.types


def test_custom_messages_round_trip_through_mcap(tmp_path: Path) -> None:
    store = project_typestore()
    bag = tmp_path / "custom"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for index, (name, values) in enumerate(SAMPLES.items()):
            msgtype = f"{MSG_PACKAGE}/msg/{name}"
            connection = writer.add_connection(f"/sample/{name}", msgtype, typestore=store)
            raw = store.serialize_cdr(to_rosbags(store, msgtype, values), msgtype)
            writer.write(connection, 1_000 + index, raw)

    read_back = {}
    with AnyReader([bag], default_typestore=store) as reader:
        for connection, _stamp, raw in reader.messages():
            name = connection.msgtype.rsplit("/", 1)[-1]
            read_back[name] = from_rosbags(reader.deserialize(raw, connection.msgtype))
    assert list(bag.glob("*.mcap")), "the bag must be MCAP"
    assert read_back == SAMPLES
