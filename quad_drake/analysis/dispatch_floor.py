"""The floor a Diagram's design sets on its speed (F7, apps/bench.py's loop_stairs_floor):
the same Diagram with every Python callback a no-op, and what pydrake's bindings cost a
Python LeafSystem."""

import contextlib
import time

import numpy as np

_CALLBACK_ARGUMENTS = {
    "DeclareVectorOutputPort": ("calc", 2),
    "DeclareAbstractOutputPort": ("calc", 2),
    "DeclarePeriodicDiscreteUpdateEvent": ("update", 2),
    "DeclarePeriodicUnrestrictedUpdateEvent": ("update", 2),
    "DeclarePeriodicPublishEvent": ("publish", 2),
    "DeclareInitializationDiscreteUpdateEvent": ("update", 0),
}
"""LeafSystem's callback-taking declarations: (the callback's keyword, its position after
self), every form the project's systems use. Cache entries keep theirs: with every output
and event a no-op, nothing evaluates them."""


def _no_op(*args):
    return None


def _zero_output(context, output):
    # A vector output's storage starts as NaN, which the plant refuses as actuation.
    output.SetZero()


@contextlib.contextmanager
def no_op_callbacks():
    """Within it, every Python LeafSystem built gets no-op callbacks: each output and event
    still dispatches from Drake to Python and does nothing there (a vector output is
    zeroed)."""
    from pydrake.systems.framework import LeafSystem

    originals = {name: getattr(LeafSystem, name) for name in _CALLBACK_ARGUMENTS}

    def replacing(name):
        keyword, position = _CALLBACK_ARGUMENTS[name]

        def declare(self, *args, **kwargs):
            callback = _zero_output if name == "DeclareVectorOutputPort" else _no_op
            if keyword in kwargs:
                kwargs[keyword] = callback
            else:
                args = args[:position] + (callback,) + args[position + 1 :]
            return originals[name](self, *args, **kwargs)

        return declare

    try:
        for name in originals:
            setattr(LeafSystem, name, replacing(name))
        yield
    finally:
        for name, original in originals.items():
            setattr(LeafSystem, name, original)


def loop_timing(step_ms, factors, cpu_per_sim) -> dict:
    """A closed loop's timing row over its repeats: per repeat the wall time per 1 ms plant
    step [ms], the real-time factor and the CPU seconds per simulated second; medians (and
    the step's p99, every factor)."""
    return {
        "median_ms": float(np.median(step_ms)),
        "p99_ms": float(np.percentile(step_ms, 99)),
        "count": len(factors),
        "realtime_factor": float(np.median(factors)),
        "realtime_factor_all": [float(f) for f in factors],
        "cpu_s_per_sim_s": float(np.median(cpu_per_sim)),
    }


def dispatch_floor(sim_seconds: float, repeats: int, scenario_name: str) -> dict:
    """The floor of a scenario's closed loop under its design: the same Diagram, every
    Python callback a no-op (so the plant, Drake's events and systems, and each Python
    output's and event's dispatch remain; the robot, unactuated, lies on the ground), over
    sim_seconds [s], `repeats` times: wall time per 1 ms plant step [ms], real-time factor
    and process CPU seconds per simulated second."""
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.diagram_builder import make_diagram
    from quad_drake.simulation.runner import prepare_simulator

    scenario = load_scenario(scenario_name=scenario_name)
    step_ms, factors, cpu_per_sim = [], [], []
    for _ in range(repeats):
        with no_op_callbacks():
            sim = make_diagram(scenario)
        simulator = prepare_simulator(scenario, sim)
        simulator.Initialize()
        start, cpu_start = time.perf_counter(), time.process_time()
        simulator.AdvanceTo(sim_seconds)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
        factors.append(sim_seconds / wall)
        cpu_per_sim.append(cpu / sim_seconds)
        step_ms.append(1e3 * wall / (sim_seconds / scenario.plant_config.time_step))
    return {
        **loop_timing(step_ms, factors, cpu_per_sim),
        "python_callbacks_per_tick": python_callbacks_per_tick(scenario_name),
        **binding_costs(),
        "scenario": scenario_name,
        "what": f"'{scenario_name}'s Diagram with every Python callback a no-op (dispatch "
        "floor), per 1 ms plant step",
        "peak_rss_mb": _peak_rss_mb(),
    }


def binding_costs(calls: int = 20000) -> dict:
    """What pydrake's bindings cost a Python LeafSystem, medians over 5 rounds of `calls`
    [us]: an input port's Eval of an up-to-date (cached) 13-vector, and a Python output's
    recompute (its cache invalidated by the time, its calc copying that input)."""
    from pydrake.systems.framework import DiagramBuilder, LeafSystem
    from pydrake.systems.primitives import ConstantVectorSource

    class _Relay(LeafSystem):
        def __init__(self):
            super().__init__()
            self.u = self.DeclareVectorInputPort("u", 13)
            self.y = self.DeclareVectorOutputPort(
                "y", 13, lambda context, output: output.SetFromVector(self.u.Eval(context))
            )

    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.ones(13)))
    relay = builder.AddSystem(_Relay())
    builder.Connect(source.get_output_port(), relay.u)
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    context = relay.GetMyContextFromRoot(root)

    def per_call(step) -> float:
        rounds = []
        for _ in range(5):
            start = time.perf_counter()
            for i in range(calls):
                step(i)
            rounds.append((time.perf_counter() - start) / calls * 1e6)
        return float(np.median(rounds))

    set_time = per_call(lambda i: root.SetTime(i * 1e-3))
    return {
        "input_eval_us": per_call(lambda i: relay.u.Eval(context)),
        "output_recompute_us": per_call(lambda i: (root.SetTime(i * 1e-3), relay.y.Eval(context)))
        - set_time,
    }


def python_callbacks_per_tick(scenario_name: str, seconds: float = 1.0) -> float:
    """The Python functions of the project's systems (every `_calc_*` and timed wrapper)
    that a scenario's closed loop calls per 2 ms control tick, counted by cProfile over
    `seconds` [s] after 1.5 s of trot."""
    import cProfile
    import pstats

    from quad_drake.common.rates import CONTROL_PERIOD
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.diagram_builder import make_diagram
    from quad_drake.simulation.runner import prepare_simulator

    scenario = load_scenario(scenario_name=scenario_name)
    simulator = prepare_simulator(scenario, make_diagram(scenario))
    simulator.Initialize()
    simulator.AdvanceTo(1.5)
    profile = cProfile.Profile()
    profile.enable()
    simulator.AdvanceTo(1.5 + seconds)
    profile.disable()
    calls = sum(
        row[1]
        for (path, _, name), row in pstats.Stats(profile).stats.items()
        if "quad_drake" in path and (name.startswith("_calc") or name == "wrapper")
    )
    return calls / (seconds / CONTROL_PERIOD)


def _peak_rss_mb() -> float:
    from quad_drake.analysis.benchmarks import peak_rss_mb

    return peak_rss_mb()
