"""One FMI 3.0 Model Exchange instance (fmpy's FMU3Model), integrated by the master like an FMI 2.0 one
(:mod:`orchestrator.fmi.integration`)."""
from __future__ import annotations

from fmpy.fmi3 import FMU3Model

from .fmi3 import Fmi3
from .integration import Integrated


class Fmi3ModelExchange(Integrated, Fmi3):
    """A loaded FMI 3.0 Model Exchange instance, driven with ``do_step``."""

    _instantiate_call = "fmi3InstantiateModelExchange"
    _UPDATE = ("fmi3UpdateDiscreteStates", "updateDiscreteStates")
    _DERIVATIVES = "getContinuousStateDerivatives"

    def _library(self):
        return FMU3Model(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)
