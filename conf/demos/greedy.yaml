# The greedy nearest-pending-tile guidance flies before training; see runway_rl/demos/.
guidance: greedy
