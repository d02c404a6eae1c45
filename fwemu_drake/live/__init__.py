"""Live sessions: the emulation flown by a pilot against the wall clock (``fwemu fly``).

:mod:`~fwemu_drake.live.session` owns the real-time loop (pause, reset, the freeze at a limit, the record),
:mod:`~fwemu_drake.live.readout` the head-up readout's values and levels, :mod:`~fwemu_drake.live.scene` the
3-D scene in Meshcat, :mod:`~fwemu_drake.live.cameras` both cameras' images rendered beside the simulation, and
:mod:`~fwemu_drake.live.cockpit` the browser page that shows them.
"""
