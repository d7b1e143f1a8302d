"""One FMI 2.0 Model Exchange instance (fmpy's FMU2Model), integrated by the master
(:mod:`orchestrator.fmi.integration`) so that it steps like a co-simulation FMU."""
from __future__ import annotations

from fmpy.fmi2 import FMU2Model

from .fmi2 import Fmi2
from .integration import Integrated


class Fmi2ModelExchange(Integrated, Fmi2):
    """A loaded FMI 2.0 Model Exchange instance, driven with ``do_step``."""

    _UPDATE = ("fmi2NewDiscreteStates", "newDiscreteStates")
    _DERIVATIVES = "getDerivatives"

    def _library(self):
        return FMU2Model(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)
