"""The loop and its runners: one pipeline per frame, in lockstep with the simulator or in real time.

:class:`~navlab.runtime.pipeline.Pipeline` turns a frame (and the drones' telemetry) into
RC commands; :func:`~navlab.runtime.flight.fly_lockstep` runs it against the simulator's
clock, :func:`~navlab.runtime.realtime.fly_realtime` against the wall clock, over TCP to
real or virtual drones. The applications (:mod:`navlab.apps`) build on these.
"""
