"""What :func:`orchestrator.run` returns: the recorded signals, the run's metrics, a DataFrame and a figure.

:class:`Results` is the master's record of a run (:class:`orchestrator.cosim.recording.Results`: ``time``,
one column per ``instance.variable``) with the metrics that metrics.json would hold. pandas and matplotlib
are imported by :meth:`Results.to_pandas` and :meth:`Results.plot` only, when they are called.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields

from .cosim import recording

__all__ = ["Results"]


@dataclass
class Results(recording.Results):
    """The signals a run recorded, and its metrics.

    Attributes
    ----------
    time : numpy.ndarray
        The time of each recorded row, s, shape (rows,); empty when the run kept no rows (``keep=False``).
    names : list of str
        The recorded columns, ``instance.variable`` (a vector's elements as ``name[1]``, ``name[2]``, ...), in
        the order of results.csv.
    data : numpy.ndarray
        The values, shape (rows, columns): floats, or objects where a column holds Strings or Binary.
    metrics : dict
        What metrics.json holds for the same run: the tracking metrics of the scenario's ``[metrics]``
        (``peak_tracking_error_rad`` etc., lists per joint), the steps, the wall time (s) and the real-time
        factor.
    complete : bool
        False when the run stopped early (then :attr:`error` says why).
    rows_seen : int
        The rows the master produced, recorded or not.
    wall_time_s, step_size_s : float
        The run's wall-clock time and the master step, s.
    fmu_steps_s : dict
        Each FMU instance's communication step, s.
    calculated : dict
        The calculated parameters after initialisation, by ``instance.name``.
    stopped_by : dict or None
        ``{"fmu", "time"}`` when an FMU ended the run, else None.

    Examples
    --------
    >>> import orchestrator
    >>> r = orchestrator.run(stop_time=1.0)                         # doctest: +SKIP
    >>> r.vector("plant.theta").shape                               # doctest: +SKIP
    (2001, 3)
    >>> r.to_pandas().columns[:2].tolist()                          # doctest: +SKIP
    ['time', 'planner.theta_ref[1]']
    """

    metrics: dict = field(default_factory=dict)

    @classmethod
    def of(cls, master_results: recording.Results, metrics: dict, time=None, data=None) -> "Results":
        """These results from the master's ``master_results`` and ``metrics`` (metrics.json's dict); ``time``
        and ``data``, if given, replace the master's (the rows kept beside the run's other observers)."""
        values = {f.name: getattr(master_results, f.name) for f in fields(recording.Results)}
        if time is not None:
            values.update(time=time, data=data)
        return cls(**values, metrics=metrics)

    def column(self, name: str):
        """One recorded column.

        Parameters
        ----------
        name : str
            ``instance.variable``, as in results.csv's header (``"plant.theta[1]"``).

        Returns
        -------
        numpy.ndarray
            Its values, shape (rows,).

        Raises
        ------
        KeyError
            No such column was recorded.
        """
        return super().column(name)

    def vector(self, name: str):
        """A signal by name: one column, or a vector's elements ``name[1..n]`` side by side.

        Parameters
        ----------
        name : str
            ``"plant.theta"`` (its elements ``plant.theta[1]``, ``[2]``, ``[3]``) or one column's name.

        Returns
        -------
        numpy.ndarray
            Shape (rows, n): the elements in order (n = 1 for a column).

        Raises
        ------
        KeyError
            No such signal was recorded.
        """
        return super().vector(name)

    def to_pandas(self):
        """The rows as a DataFrame: the columns of results.csv, ``time`` (s) first, on a plain RangeIndex.

        Returns
        -------
        pandas.DataFrame
            One row per recorded row; floats, or objects in a column of Strings or Binary.

        Examples
        --------
        >>> df = orchestrator.run(stop_time=0.2).to_pandas()          # doctest: +SKIP
        >>> df["plant.theta[1]"].max()                                # doctest: +SKIP
        """
        import numpy as np
        import pandas as pd

        columns = ["time"] + list(self.names)
        if self.data.dtype != object:
            return pd.DataFrame(np.column_stack([self.time, self.data]) if len(self.time) else
                                np.zeros((0, len(columns))), columns=columns)
        frame = {"time": self.time, **{n: self.data[:, i] for i, n in enumerate(self.names)}}
        return pd.DataFrame(frame, columns=columns)

    def plot(self, *signals, ax=None):
        """The signals against time, in one axes.

        Parameters
        ----------
        *signals : str
            Signal names (:meth:`vector`): a vector name draws a line for each of its elements. None given:
            every recorded column.
        ax : matplotlib.axes.Axes, optional
            The axes to draw in (default: a new figure's).

        Returns
        -------
        matplotlib.figure.Figure
            The figure, one line per element, each labelled with its column's name. The backend is the
            process's own (inline in a notebook): none is chosen here.

        Raises
        ------
        KeyError
            A signal was not recorded.

        Examples
        --------
        >>> fig = r.plot("plant.theta", "planner.theta_ref")          # doctest: +SKIP
        """
        columns = [c for s in signals for c in recording.signal_columns(self.names, s)] if signals \
            else list(range(len(self.names)))
        if ax is None:
            import matplotlib.pyplot as plt

            fig, ax = plt.subplots(figsize=(8, 4))
        for c in columns:
            ax.plot(self.time, self.data[:, c], lw=0.9, label=self.names[c])
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
        if 0 < len(columns) <= 12:
            ax.legend(fontsize=8)
        return ax.figure
