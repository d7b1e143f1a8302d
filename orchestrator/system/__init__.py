"""Layer 2, the system description: scenarios (TOML, SSP, OSP, a lone FMU), contracts, port maps, inputs from files."""
