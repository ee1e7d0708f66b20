"""Recorders: simulate() sinks that stream a run into Rerun (.rrd) and MCAP files.

>>> from tether_viz.record import RerunRecorder, McapRecorder            # doctest: +SKIP
>>> simulate(scenario, sinks=[RerunRecorder("x.rrd"), McapRecorder("x.mcap")])  # doctest: +SKIP

Read them back with ``tether_viz.recording.load``. The names of topics and entities are in ``channels``.
"""


def __getattr__(name):  # lazy: importing rerun costs ~1 s, mcap almost nothing
    if name == "RerunRecorder":
        from tether_viz.record.rrd import RerunRecorder

        return RerunRecorder
    if name == "McapRecorder":
        from tether_viz.record.mcap_log import McapRecorder

        return McapRecorder
    raise AttributeError(name)


__all__ = ["McapRecorder", "RerunRecorder"]
