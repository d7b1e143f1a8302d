"""Layer 3, the co-simulation loop: the master's order of a communication point, the exchange, recording, real time."""
