"""Moved to ``runway_rl.reporting``; these aliases keep older imports working
(``runway_rl.runtime.flight_log``). New code imports ``runway_rl.reporting.*``."""
