"""Layer 5, tools on top of a run: SSP export, analysis, parameter sweeps."""
