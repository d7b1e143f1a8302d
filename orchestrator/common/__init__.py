"""Below every layer: the errors a run ends with, files, temporary folders and the way the process exits."""
