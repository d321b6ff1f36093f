"""A run's log (docs/daemon.md, "Logs"): the writer (`writer`, in a process of its own:
`writer_process`, fed by the daemon's `run_log`), the live view (`live_view`), the readers
(`scan`, `reader`, `protobuf`), `recover` for a killed run's file, the world as Foxglove's
messages (`scene`, fed by `world_feed`), pictures of it (`render`), the replay to Foxglove
(`replay`) and the shipped Foxglove layout (`foxglove_layout`). Imports nothing of ours above
`sea_modules.protocol`."""
