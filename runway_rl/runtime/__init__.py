"""The ground station: fly a guidance (trained policy or baseline) on real or simulated quads.

One idea per module:

* ``frames``       vehicle local NED (m) <-> runway frame (m): origin, heading
* ``transport``    the messages and the small link interface; ``json_udp`` and ``mavlink``
                   implement it over UDP
* ``fleet_state``  per-quad latest state, packet validation and counters, failure detection
* ``tiles``        the inspected-tile map from received positions (the env's coverage code)
* ``observation``  the env-shaped TensorDict a guidance reads (the env's own functions)
* ``guidances``    which guidance flies: a torch or ONNX policy, or a baseline
* ``onnx_actor``   ONNX export of a trained actor and its onnxruntime module
* ``loop``         the fixed-rate decision loop (monotonic clock, hold on exit)
* ``clock``        real (optionally accelerated) and manual clocks
* ``flight_log``   one JSON line per tick, read back as a plottable ``Flight``
* ``sim_vehicles`` software in the loop: the dynamics env as N UDP vehicles, with link faults
* ``lockstep``     runtime and vehicles interleaved on one manual clock (deterministic tests)
* ``cli_config``   the typed Hydra schemas of the three CLIs

CLIs: ``python -m runway_rl.guide``, ``python -m runway_rl.sitl``, ``python -m runway_rl.export``.
"""
