"""MCAP files (mcap.dev, format version 0), read and written in bulk with numpy.

`records` holds the opcodes and record layouts once; `summary` reads a file's summary section
(channels, chunk indexes, statistics) from its footer; `bulk` reads the raw messages of an
indexed MCAP bag chunk by chunk as rosbags would yield them (`read_bulk`); `writer` writes a
ROS 2 MCAP file in numpy batches (`McapFile`, `MessageBatch`), with chunk and summary CRCs.
"""
