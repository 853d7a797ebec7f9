"""Signal logs: Drake VectorLogSinks on named ports, read back as named numpy arrays."""

from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, Multiplexer, VectorLogSink


@dataclass
class SignalLogs:
    """Logged signals: `time[name]` (N,) [s] and `data[name]` (N, n) per signal name."""

    time: dict[str, np.ndarray] = field(default_factory=dict)
    data: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.data:
            raise KeyError(f"no signal '{name}' was logged; logged: {sorted(self.data)}")
        return self.data[name]

    def t(self, name: str) -> np.ndarray:
        """Sample times [s] of signal `name`."""
        self[name]
        return self.time[name]

    def save_npz(self, path: str | pathlib.Path) -> pathlib.Path:
        """Writes every signal as `<name>` and `<name>__t` arrays in one .npz file."""
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for name in self.data:
            arrays[name] = self.data[name]
            arrays[f"{name}__t"] = self.time[name]
        np.savez_compressed(path, **arrays)
        return path

    @staticmethod
    def load(path: str | pathlib.Path) -> SignalLogs:
        """Reads a file written by save_npz (a run's logs.npz). Raises ValueError naming the
        file if it is missing or is not such a file."""
        path = pathlib.Path(path)
        if not path.is_file():
            raise ValueError(f"no logs file '{path}'")
        logs = SignalLogs()
        try:
            f = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as e:
            raise ValueError(f"'{path}' is not a logs file written by m2v2 ({e})") from None
        if not isinstance(f, np.lib.npyio.NpzFile):
            raise ValueError(f"'{path}' is not a logs file written by m2v2 (a single array)")
        with f:
            for key in f.files:
                if not key.endswith("__t"):
                    if f"{key}__t" not in f.files:
                        raise ValueError(f"'{path}': signal '{key}' has no sample times: not a logs file "
                                         f"written by m2v2")
                    logs.data[key] = f[key]
                    logs.time[key] = f[f"{key}__t"]
        return logs


class SignalLogger:
    """Collects named ports while a diagram is built and logs them all, every `period` s,
    through one Multiplexer into one VectorLogSink: call `finish` before the builder's
    Build().

    One sink, not one per signal: each sink is a system with its own periodic publish event,
    and the simulator visits every system's events each step; ~45 sinks cost ~100 us a 1 ms
    tick (BUILD_NOTES.md, Simulation speed). The samples and times are the same.
    """

    def __init__(self, builder: DiagramBuilder, period: float):
        self._builder = builder
        self._period = period
        self._ports: dict[str, OutputPort] = {}
        self._rows: dict[str, slice] = {}
        self._sink: VectorLogSink | None = None

    def log(self, name: str, port: OutputPort) -> None:
        """Logs `port` every `period` s under `name`."""
        if name in self._ports:
            raise ValueError(f"signal '{name}' is logged twice")
        if self._sink is not None:
            raise ValueError(f"signal '{name}': the logger is finished; log every signal before finish()")
        self._ports[name] = port

    def finish(self) -> None:
        """Adds the multiplexer and the sink for every logged signal (once, before Build)."""
        if self._sink is not None or not self._ports:
            return
        sizes = [port.size() for port in self._ports.values()]
        mux = self._builder.AddNamedSystem("log_signals_mux", Multiplexer(sizes))
        start = 0
        for i, (name, port) in enumerate(self._ports.items()):
            self._builder.Connect(port, mux.get_input_port(i))
            self._rows[name] = slice(start, start + sizes[i])
            start += sizes[i]
        self._sink = LogVectorOutput(mux.get_output_port(), self._builder, self._period)
        self._sink.set_name("log_signals")

    def read(self, root_context: Context) -> SignalLogs:
        """Returns everything logged so far in the simulation of `root_context`."""
        logs = SignalLogs()
        if not self._ports:
            return logs
        if self._sink is None:
            raise ValueError("the signal logger was never finished: call finish() before the diagram is built")
        log = self._sink.FindLog(root_context)
        times, data = log.sample_times(), log.data()
        for name, rows in self._rows.items():
            logs.time[name] = times.copy()
            logs.data[name] = data[rows].T.copy()
        return logs
