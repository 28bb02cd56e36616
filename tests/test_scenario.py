"""Tests scenario loading: the named scenarios, --scenario-text merging, key-naming errors,
the apps' bad-input contract, and the dump_scenario round trip."""

import dataclasses
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import pytest

from quad_drake.common.config_loading import ConfigError, load_typed
from quad_drake.control.controller_config import ControllerConfig
from quad_drake.robot.model import RobotConfig
from quad_drake.scenario import (
    DEFAULT_SCENARIO_FILE,
    Scenario,
    dump_scenario,
    load_scenario,
    scenario_names,
)
from quad_drake.terrain.terrains import Flat, Slope, Stairs, Step

_REPO = Path(__file__).resolve().parent.parent


def _comparable(value):
    """A plain-data image of a config value. Drake's bound config structs (plant_config,
    simulator_config) have no __eq__, so they compare field by field."""
    if dataclasses.is_dataclass(value):
        return (
            type(value).__name__,
            {
                field.name: _comparable(getattr(value, field.name))
                for field in dataclasses.fields(value)
            },
        )
    if hasattr(value, "__fields__"):
        return (
            type(value).__name__,
            {field.name: getattr(value, field.name) for field in value.__fields__},
        )
    if isinstance(value, list):
        return [_comparable(item) for item in value]
    return value


def _fields_except(scenario, name):
    return {
        field.name: _comparable(getattr(scenario, field.name))
        for field in dataclasses.fields(scenario)
        if field.name != name
    }


class TestNamedScenarios(unittest.TestCase):
    """apps/scenarios.yaml."""

    def test_all_load(self):
        """Every named scenario loads to a valid Scenario."""
        names = scenario_names()
        self.assertEqual(DEFAULT_SCENARIO_FILE, _REPO / "apps" / "scenarios.yaml")
        self.assertTrue({"stand", "stand_on_step", "stairs_blind_15cm"} <= set(names), names)
        for name in names:
            with self.subTest(scenario=name):
                dut = load_scenario(scenario_name=name)
                self.assertIsInstance(dut, Scenario)
                self.assertIsInstance(dut.terrain, (Flat, Stairs, Step, Slope))
                dut.validate()

    def test_values(self):
        """The YAML's tags and values reach the dataclasses."""
        self.assertEqual(load_scenario(scenario_name="stand").terrain, Flat())
        self.assertEqual(
            load_scenario(scenario_name="stand_on_step").terrain,
            Step(height=0.10, x=0.10, depth=0.30, width=0.20, y=-0.20),
        )
        dut = load_scenario(scenario_name="stairs_blind_15cm")
        self.assertEqual(
            dut.terrain,
            Stairs(step_height=0.15, step_depth=0.30, num_steps=5, width=1.6, start_x=0.8),
        )
        self.assertEqual(dut.robot, RobotConfig(name="a1"))
        self.assertEqual(dut.duration, 15.0)
        self.assertTrue(dut.controller.early_contact and dut.controller.walking_plane)
        # Unset keys keep the dataclass defaults.
        self.assertEqual(_comparable(dut.plant_config), _comparable(Scenario().plant_config))
        self.assertEqual(dut.plant_config.discrete_contact_approximation, "similar")

    def test_perceptive_climber_is_the_blind_one_with_the_camera(self):
        """stairs_perceptive_15cm's controller merges the blind climber's (`<<:`): the same
        keys, its map from the camera instead of the feet."""
        blind = load_scenario(scenario_name="stairs_blind_15cm").controller
        perceptive = load_scenario(scenario_name="stairs_perceptive_15cm").controller
        self.assertTrue(blind.stair_model.enabled and not blind.perception)
        self.assertTrue(perceptive.perception and not perceptive.stair_model.enabled)
        self.assertEqual(
            dataclasses.replace(perceptive, perception=False, stair_model=blind.stair_model), blind
        )


class TestMergeKeys(unittest.TestCase):
    """YAML merge keys (`<<: *anchor`) load as PyYAML reads them, checked key by key."""

    def test_a_key_beside_the_merge_wins(self):
        text = (
            "first: &shared {early_contact: false, swing: {height: 0.12}}\n"
            "second:\n  <<: *shared\n  swing: {height: 0.2}\n"
        )

        @dataclasses.dataclass
        class Two:
            first: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
            second: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)

        dut = load_typed(schema=Two, data=text)
        self.assertFalse(dut.second.early_contact)
        self.assertEqual(dut.second.swing.height, 0.2)
        self.assertEqual(dut.first.swing.height, 0.12)

    def test_an_unknown_key_in_a_merged_mapping_is_named(self):
        text = "first: &shared {no_such_key: 1}\nsecond: {<<: *shared}\n"

        @dataclasses.dataclass
        class Two:
            first: dict = dataclasses.field(default_factory=dict)
            second: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)

        with self.assertRaisesRegex(ConfigError, r"^second\.no_such_key: unknown key"):
            load_typed(schema=Two, data=text)


class TestScenarioText(unittest.TestCase):
    """--scenario-text is merged over the named scenario."""

    def test_robot_only(self):
        """'robot: {name: go1}' changes the robot and nothing else."""
        base = load_scenario(scenario_name="stairs_blind_15cm")
        dut = load_scenario(scenario_name="stairs_blind_15cm", scenario_text="robot: {name: go1}")
        self.assertEqual(dut.robot.name, "go1")
        self.assertEqual(_fields_except(dut, "robot"), _fields_except(base, "robot"))

    def test_untagged_terrain_refines(self):
        """An untagged terrain mapping over !Stairs keeps it a Stairs, changing one field."""
        base = load_scenario(scenario_name="stairs_blind_15cm")
        dut = load_scenario(
            scenario_name="stairs_blind_15cm", scenario_text="terrain: {step_depth: 0.25}"
        )
        self.assertIsInstance(dut.terrain, Stairs)
        self.assertEqual(dut.terrain, dataclasses.replace(base.terrain, step_depth=0.25))
        self.assertEqual(_fields_except(dut, "terrain"), _fields_except(base, "terrain"))

    def test_tagged_terrain_replaces(self):
        """A tagged terrain replaces the named one; its unset fields are the defaults."""
        dut = load_scenario(
            scenario_name="stairs_blind_15cm", scenario_text="terrain: !Slope {angle_deg: 12}"
        )
        self.assertEqual(dut.terrain, Slope(angle_deg=12.0))


class TestBadInput(unittest.TestCase):
    """Bad input raises ConfigError whose message starts with the offending key."""

    CASES = [
        ("terrain: {stepdepth: 0.25}", "terrain.stepdepth"),
        ("foo: 1", "foo"),
        ("duration: abc", "duration"),
        ("terrain: !Stairs {num_steps: 2.5}", "terrain.num_steps"),
        ("terrain: !Foo {}", "terrain"),
        ("robot: {name: spot}", "robot.name"),
        ("terrain: {step_height: -0.1}", "terrain.step_height"),
        ("plant_config: {time_step: abc}", "plant_config.time_step"),
        ("friction: 0", "friction"),
        ("duration: [1", "yaml"),
    ]

    def test_scenario_text(self):
        for text, key in self.CASES:
            with self.subTest(text=text):
                with self.assertRaises(ConfigError) as raised:
                    load_scenario(scenario_name="stairs_blind_15cm", scenario_text=text)
                message = str(raised.exception)
                self.assertTrue(message.startswith(f"{key}: "), message)
                self.assertNotIn("\n", message)

    def test_unknown_scenario(self):
        """An unknown name is reported against --scenario, listing the known ones."""
        with self.assertRaisesRegex(ConfigError, r"^--scenario: .*'no_such'.*stairs_blind_15cm"):
            load_scenario(scenario_name="no_such")

    def test_missing_file(self):
        with self.assertRaisesRegex(ConfigError, r"^--scenario-file: "):
            load_scenario(scenario_name="stand", scenario_file="/nonexistent/scenarios.yaml")


class TestAppContract(unittest.TestCase):
    """apps/simulate.py on bad input: exit status 2, one stderr line naming the key, no
    traceback (the apps' contract, quad_drake/cli.py)."""

    @pytest.mark.slow
    def test_bad_scenario_text(self):
        for text, key in [
            ("terrain: {stepdepth: 0.25}", "terrain.stepdepth"),
            ("robot: {name: spot}", "robot.name"),
        ]:
            with self.subTest(text=text):
                result = subprocess.run(
                    [
                        sys.executable,
                        "apps/simulate.py",
                        "--scenario",
                        "stairs_blind_15cm",
                        "--scenario-text",
                        text,
                        "--no-meshcat",
                        "--quiet",
                    ],
                    cwd=_REPO,
                    capture_output=True,
                    text=True,
                    timeout=120,
                )
                self.assertEqual(result.returncode, 2, result.stderr)
                self.assertNotIn("Traceback", result.stderr)
                lines = result.stderr.strip().splitlines()
                self.assertEqual(len(lines), 1, result.stderr)
                self.assertIn(key, lines[0])
                self.assertEqual(result.stdout, "")


class TestAppExitStatus(unittest.TestCase):
    """apps/simulate.py exits 0 when the run met its goal and 1 when the robot fell."""

    @pytest.mark.slow
    def test_fall_and_success(self):
        for text, status in [
            ("actuators: {torque_limit_fraction: 0.01}", 1),  # the legs give way at once
            ("{}", 0),
        ]:
            with self.subTest(text=text):
                result = subprocess.run(
                    [
                        sys.executable,
                        "apps/simulate.py",
                        "--scenario",
                        "stand",
                        "--duration",
                        "0.3",
                        "--scenario-text",
                        text,
                        "--no-meshcat",
                        "--quiet",
                    ],
                    cwd=_REPO,
                    capture_output=True,
                    text=True,
                    timeout=120,
                )
                self.assertEqual(result.returncode, status, result.stdout + result.stderr)
                self.assertIn('"fell": true' if status else '"fell": false', result.stdout)


class TestDump(unittest.TestCase):
    """dump_scenario writes a named scenario that loads back to the same Scenario."""

    def _round_trip(self, scenario, name):
        text = dump_scenario(scenario, name)
        with tempfile.TemporaryDirectory() as directory:
            path = Path(directory) / "resolved.yaml"
            path.write_text(text)
            self.assertEqual(scenario_names(path), [name])
            return load_scenario(scenario_name=name, scenario_file=path)

    def test_round_trip(self):
        """Every field, Drake's config structs included, survives dump and reload."""
        cases = [
            ("stand_on_step", ""),
            ("stairs_blind_15cm", ""),
            (
                "stairs_blind_15cm",
                "{robot: {name: go2}, seed: 7, duration: 1.5, stop_on_fall: false, "
                "terrain: !Stairs {step_heights: [0.1, 0.12], num_steps: 2, descending: true, "
                "yaw_deg: -15}, plant_config: {time_step: 0.002}, "
                "simulator_config: {max_step_size: 0.01}}",
            ),
            ("stand", "terrain: !Slope {angle_deg: 12}"),
        ]
        for name, text in cases:
            with self.subTest(scenario=name, text=text):
                scenario = load_scenario(scenario_name=name, scenario_text=text)
                dut = self._round_trip(scenario, "resolved")
                self.assertEqual(type(dut.terrain), type(scenario.terrain))
                self.assertEqual(_comparable(dut), _comparable(scenario))
        # The comparison does see a change.
        changed = load_scenario(
            scenario_name="stand_on_step", scenario_text="plant_config: {time_step: 0.002}"
        )
        self.assertNotEqual(
            _comparable(changed), _comparable(load_scenario(scenario_name="stand_on_step"))
        )

    def test_round_trip_flat(self):
        """Flat, the first TerrainVariant, is dumped untagged (`terrain: {}`), and the
        reload refuses it ("terrain: needs a type tag"). Known bug; see dump_scenario."""
        scenario = load_scenario(scenario_name="stand")
        dut = self._round_trip(scenario, "resolved")
        self.assertEqual(_comparable(dut), _comparable(scenario))


class TestIdentifiedHeuristics(unittest.TestCase):
    def test_robot_file_is_loaded(self):
        from quad_drake.control.controller_diagram import ControllerConfig
        from quad_drake.simulation.diagram_builder import load_heuristics

        heuristics = load_heuristics("robot", robot_name="a1")
        heuristics.validate()
        # The identified values are the robot's, not the paper's printed A1 values.
        self.assertNotEqual(heuristics.k_vx, 0.072)
        self.assertEqual(ControllerConfig().heuristics_file, "robot")

    def test_missing_file_names_the_key(self):
        from quad_drake.common.config_loading import ConfigError
        from quad_drake.simulation.diagram_builder import load_heuristics

        with self.assertRaisesRegex(ConfigError, r"^controller\.heuristics_file: "):
            load_heuristics("no/such/file.yaml", robot_name="a1")
