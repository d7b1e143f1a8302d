"""The error that stops a run before it starts (command line: exit status 2)."""


class ScenarioError(ValueError):
    """A scenario, an argument or an FMU's fit to its role is wrong; the message names the key and the value."""
