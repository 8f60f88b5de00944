"""Observables: the protocol, the user's own, one declaration of units, one rule for replicas."""

import math

import numpy as np
import pytest
import xarray as xr

from drivengas import io, sweep
from drivengas.analysis.statistics import combine_replicas
from drivengas.config import load_config
from drivengas.md import observables as obs
from drivengas.md.checkpoint import read_checkpoint
from drivengas.md.runner import RUN_QUANTITIES, run_context, run_simulation

SMALL = [
    "system.n_particles=300",
    "system.box=40.0",
    'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0},'
    ' {shape="disk", x=24.0, y=20.0, radius=3.0}]',
    "run.equilibration=20",
    "run.collisions_per_particle=60",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=3",
    "run.structure_k_max=1.0",
]
EQUILIBRATION_STEPS, TOTAL_STEPS = 10, 40


class PeculiarEnergy(obs.Observable):
    """Every third step (both phases): the step's index and N T from its own sum of |v - <v>|^2."""

    name = "peculiar_energy"
    quantities = (obs.Quantity("peculiar_energy_mean", "E", "mean of N T", error=True),)
    phase = "all"
    every = 3

    def prepare(self, context):
        self.context, self.index, self.energy = context, [], []

    def sample(self, sim, step):
        v = np.array(sim.velocities())
        u = v - v.sum(axis=0) / v.shape[0]
        self.index.append(step.index)
        self.energy.append(0.5 * float((u * u).sum()))

    def state(self):
        return {"index": np.array(self.index, dtype=np.int64), "energy": np.array(self.energy)}

    def from_state(self, state):
        self.index, self.energy = state["index"].tolist(), state["energy"].tolist()
        return self

    def to_dataset(self):
        return xr.Dataset(
            {"peculiar_energy": ("energy_sample", np.array(self.energy), {"units": "E",
                                 "long_name": "N T of the peculiar velocities"})},
            coords={"energy_sample": ("energy_sample", np.array(self.index), {"units": "1"})},
        )  # fmt: skip

    def summary(self):
        values = np.array(self.energy)
        error = float(values.std(ddof=1) / math.sqrt(values.size))
        return {"peculiar_energy_mean": float(values.mean()), "peculiar_energy_mean_err": error}


@pytest.fixture(scope="module")
def with_own(tmp_path_factory):
    out = tmp_path_factory.mktemp("own")
    return out, run_simulation(load_config(assignments=SMALL), out, observables=[PeculiarEnergy()])


def test_a_users_observable_goes_into_the_summary_and_the_file(with_own):
    out, output = with_own
    ds = io.read_dataset(out / "result.nc")
    # due after steps 3, 6, ..., 39, equilibration included (phase "all")
    np.testing.assert_array_equal(ds["energy_sample"].values, np.arange(3, TOTAL_STEPS + 1, 3))
    assert ds["peculiar_energy"].attrs["units"] == "E"
    # the same quantity by the built-in observable: T(t) in T_MF at every step
    n, t_mf = output.summary["n_particles"], output.summary["t_mf"]
    builtin = ds["temperature"].values[2::3] * t_mf * n
    np.testing.assert_allclose(ds["peculiar_energy"].values, builtin, rtol=1e-12)
    assert output.summary["peculiar_energy_mean"] == pytest.approx(builtin.mean(), rel=1e-12)
    assert output.summary["peculiar_energy_mean_err"] > 0
    assert ds.attrs["peculiar_energy_mean"] == output.summary["peculiar_energy_mean"]


def test_the_builtin_results_do_not_change_with_a_users_observable(with_own, tmp_path):
    _, output = with_own
    plain = run_simulation(load_config(assignments=SMALL), tmp_path)
    xr.testing.assert_identical(
        plain.dataset.drop_attrs(),
        output.dataset.drop_vars(["peculiar_energy", "energy_sample"]).drop_attrs(),
    )


def test_a_users_observable_resumes_bit_for_bit(with_own, tmp_path):
    _, output = with_own
    config = load_config(assignments=SMALL)
    run_simulation(config, tmp_path, until_step=17, observables=[PeculiarEnergy()])
    saved = read_checkpoint(tmp_path / "checkpoint.npz").observables["peculiar_energy"]
    assert saved["index"].tolist() == [3, 6, 9, 12, 15]
    resumed = run_simulation(config, tmp_path, resume=True, observables=[PeculiarEnergy()])
    xr.testing.assert_identical(output.dataset.drop_attrs(), resumed.dataset.drop_attrs())
    # resumed without it, a checkpoint that has its state is refused
    run_simulation(config, tmp_path / "b", until_step=17)
    with pytest.raises(ValueError, match="no state of the observable 'peculiar_energy'"):
        run_simulation(config, tmp_path / "b", resume=True, observables=[PeculiarEnergy()])


def test_names_that_clash_are_refused(tmp_path):
    class Twin(PeculiarEnergy):
        name = "temperature"

    config = load_config(assignments=[*SMALL, "run.collisions_per_particle=10"])
    with pytest.raises(ValueError, match="two observables are named 'temperature'"):
        run_simulation(config, observables=[Twin()])

    class SameKey(PeculiarEnergy):
        def summary(self):
            return {"z": 1.0}

    with pytest.raises(ValueError, match="summary key 'z'.*'collisions'"):
        run_simulation(config, tmp_path, observables=[SameKey()])
    assert (tmp_path / "checkpoint.npz").exists()  # written before the results


# -- the protocol, for every built-in observable


@pytest.fixture(scope="module")
def checkpointed(tmp_path_factory):
    out = tmp_path_factory.mktemp("checkpointed")
    config = load_config(assignments=SMALL)
    run_simulation(config, out, until_step=33)
    return config, read_checkpoint(out / "checkpoint.npz")


@pytest.mark.parametrize("index", range(len(obs.BUILTIN)))
def test_state_round_trips_through_from_state(checkpointed, index):
    config, saved = checkpointed
    fresh = obs.default_observables()
    context = run_context(config)
    for one in fresh:
        one.prepare(context)
    for one in fresh:  # the collisions read the temperature's state
        one.from_state(saved.observables[one.name])
    observable = fresh[index]
    state = observable.state()
    assert state.keys() == saved.observables[observable.name].keys()
    for key, value in state.items():
        np.testing.assert_array_equal(value, saved.observables[observable.name][key])
        assert np.asarray(value).dtype == np.asarray(saved.observables[observable.name][key]).dtype


def test_the_builtins_sample_where_they_are_due(checkpointed):
    config, saved = checkpointed
    states = saved.observables
    measured = 33 - EQUILIBRATION_STEPS
    assert states["temperature"]["sample_time"].size == 33  # both phases
    assert states["collisions"]["step_duration"].size == measured
    assert states["velocity"]["sample_a2"].size == measured
    # run.structure_every = 3: measured steps 12, 15, ..., 33
    assert states["local_a2"]["local_m4"].shape == (8, 2)
    assert states["structure"]["samples"].shape[0] == 8 and states["maps"]["n_samples"] == 8
    # intervals of 5 steps (run.interval / run.sample_every), 2 intruders: 4 closed, 3 steps open
    assert states["forces"]["forces"].shape == (measured // 5, 2, 2) == (4, 2, 2)
    assert states["forces"]["interval_steps"] == measured % 5


@pytest.mark.parametrize(
    ("name", "key", "bad"),
    [
        ("velocity", "velocity_counts", np.zeros(7)),
        ("forces", "forces", np.zeros((2, 3, 2))),
        ("local_a2", "local_m4", np.zeros((8, 5))),
        ("maps", "counts", np.zeros((3, 3))),
        ("structure", "mode_sums", np.zeros(4, dtype=complex)),
        ("temperature", "sample_time", np.zeros(3)),
    ],
)
def test_from_state_refuses_arrays_that_do_not_fit(checkpointed, name, key, bad):
    config, saved = checkpointed
    observable = next(o for o in obs.default_observables() if o.name == name)
    observable.prepare(run_context(config))
    with pytest.raises(ValueError):
        observable.from_state({**saved.observables[name], key: bad})


def test_due_follows_every_and_phase():
    class Probe(PeculiarEnergy):
        pass

    probe = Probe()
    step = type("S", (), {})
    for phase, every, index, measuring, due in [
        ("all", 3, 3, False, True),
        ("all", 3, 4, True, False),
        ("measurement", 3, 3, False, False),
        ("measurement", 1, 7, True, True),
        ("measurement", 0, 6, True, False),
    ]:
        probe.phase, probe.every = phase, every
        s = step()
        s.index, s.measuring = index, measuring
        assert probe.due(s) is due, (phase, every, index, measuring)


# -- one declaration of units


def test_every_summary_number_is_declared_once_with_its_units(with_own):
    _, output = with_own
    declared = {q.name: q for q in (*obs.STATE_POINT_QUANTITIES, *RUN_QUANTITIES)}
    for cls in (*obs.BUILTIN, PeculiarEnergy):
        for q in cls.quantities:
            assert q.name not in declared, f"{q.name} declared twice"
            declared[q.name] = q
    summary = output.summary
    not_numbers = {"intruder_forces", "pair_axis", "energy_unit"}
    for key in summary:
        if key in not_numbers or key.endswith("_units"):
            continue
        base = key[: -len("_err")] if key.endswith("_err") else key
        assert base in declared, f"summary key {key} has no declaration"
        if key.endswith("_err"):
            assert declared[base].error, f"{key} without error=True"
    for name, q in declared.items():
        assert name in summary, name
        if q.error:
            assert f"{name}_err" in summary, name
        if f"{name}_units" in summary:
            assert summary[f"{name}_units"] == q.units, name
    assert summary["force_units"] == declared["force_x"].units
    # sweep.nc's variables take their units and meanings from the same declarations
    for table in (sweep.OBSERVABLES, sweep.REPLICA_SCALARS, sweep.POINT_SCALARS):
        for name, (units, long_name) in table.items():
            assert (units, long_name) == (declared[name].units, declared[name].long_name)
    # and sweep.nc merges exactly the quantities declared with merge, each with its error
    assert list(sweep.OBSERVABLES) == [name for name, q in declared.items() if q.merge]
    assert {"temperature", "force_x", "force_z", "z", "a2"} <= set(sweep.OBSERVABLES)
    with pytest.raises(ValueError, match="merge needs error"):
        obs.Quantity("x", "1", "a merged number without an error", merge=True)


# -- combining replicas: one rule, two errors


def test_combine_replicas_against_a_loop():
    rng = np.random.default_rng(3)
    values = rng.normal(1.0, 0.1, (6, 4))
    errors = rng.uniform(0.01, 0.1, (6, 4))
    values[0, 1] = values[2, :3] = np.nan  # unfinished replicas
    errors[1, 2] = np.nan  # a replica without an error
    errors[3, :] = np.nan  # no errors at all
    propagated = combine_replicas(values, errors)
    scatter = combine_replicas(values, errors, error="scatter")
    larger = combine_replicas(values, errors, error="larger")
    for i in range(values.shape[0]):
        with_error = [j for j in range(4) if np.isfinite(values[i, j] + errors[i, j])]
        finite = [j for j in range(4) if np.isfinite(values[i, j])]
        if with_error:
            m = sum(values[i, j] for j in with_error) / len(with_error)
            assert propagated.mean[i] == pytest.approx(m)
            e = math.sqrt(sum(errors[i, j] ** 2 for j in with_error)) / len(with_error)
            assert propagated.error[i] == pytest.approx(e)
        else:
            assert math.isnan(propagated.mean[i]) and math.isnan(propagated.error[i])
        if len(with_error) >= 2:
            chi2 = sum(((values[i, j] - m) / errors[i, j]) ** 2 for j in with_error)
            assert propagated.chi2[i] == pytest.approx(chi2)
        m = sum(values[i, j] for j in finite) / len(finite)
        assert scatter.mean[i] == pytest.approx(m) and scatter.n_replicas[i] == len(finite)
        if len(finite) >= 2:
            s = math.sqrt(sum((values[i, j] - m) ** 2 for j in finite) / (len(finite) - 1))
            assert scatter.error[i] == pytest.approx(s / math.sqrt(len(finite)))
        else:
            assert scatter.error[i] == errors[i, finite[0]] or math.isnan(errors[i, finite[0]])
        assert larger.mean[i] == pytest.approx(m) and larger.n_replicas[i] == len(finite)
        if len(finite) >= 2 and with_error:
            e = math.sqrt(sum(errors[i, j] ** 2 for j in with_error)) / len(with_error)
            assert larger.error[i] == pytest.approx(max(e, s / math.sqrt(len(finite))))
        else:
            np.testing.assert_equal(larger.error[i], scatter.error[i])
    with pytest.raises(ValueError, match="error = 'median'"):
        combine_replicas(values, errors, error="median")


def test_sweep_and_reproduce_use_the_one_rule():
    from drivengas.reproduce import analysis

    rng = np.random.default_rng(4)
    values, errors = rng.normal(size=(5, 3)), rng.uniform(0.1, 1.0, (5, 3))
    mean, err, chi2, n = analysis.combine_replicas(values, errors)
    expected = combine_replicas(values, errors, error="propagated")
    np.testing.assert_array_equal(mean, expected.mean)
    np.testing.assert_array_equal(err, expected.error)
    np.testing.assert_array_equal(chi2, expected.chi2)
    assert sweep.REPLICA_ERROR == "larger"


def test_two_replicas_that_agree_keep_their_own_errors():
    """The scatter of two close replicas is no error bar: the larger rule keeps theirs."""
    values = np.array([0.0180, 0.0165])
    errors = np.array([0.037, 0.059])
    scatter = combine_replicas(values, errors, error="scatter").error
    larger = combine_replicas(values, errors, error="larger").error
    assert scatter == pytest.approx(0.00075)  # |x1 - x2| / 2: 40 times too small
    assert larger == pytest.approx(math.hypot(0.037, 0.059) / 2)
    # many replicas whose errors are too small: the scatter wins
    rng = np.random.default_rng(5)
    values = rng.normal(0.0, 1.0, 40)
    many = combine_replicas(values, np.full(40, 0.1), error="larger")
    assert many.error == pytest.approx(np.std(values, ddof=1) / math.sqrt(40))
