"""Layer 1, the FMI adapters: one FMU, whatever its FMI version and interface, behind one set of calls (fmpy underneath)."""
