"""Every app is a console script (pyproject's [project.scripts]) and apps/<name>.py, both
running quad_drake.apps.<name>.main."""

import importlib
import tomllib
import unittest

from tests.apps import ROOT

APP_NAMES = sorted(path.stem for path in (ROOT / "apps").glob("*.py"))


class TestConsoleScripts(unittest.TestCase):
    def test_every_app_is_a_command_into_the_package(self):
        project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
        scripts = project["scripts"]
        self.assertEqual(
            sorted(scripts), sorted(f"quad-{name.replace('_', '-')}" for name in APP_NAMES)
        )
        for script, target in scripts.items():
            module_name, function_name = target.split(":")
            self.assertEqual(module_name, f"quad_drake.apps.{script[5:].replace('-', '_')}")
            module = importlib.import_module(module_name)
            self.assertTrue(callable(getattr(module, function_name)), target)

    def test_app_files_only_call_the_package(self):
        for name in APP_NAMES:
            with self.subTest(app=name):
                text = (ROOT / "apps" / f"{name}.py").read_text()
                self.assertIn(f"from quad_drake.apps.{name} import main\n", text)
                self.assertIn('if __name__ == "__main__":', text)
                self.assertNotIn("sys.path", text)
                self.assertLessEqual(len(text.splitlines()), 6)


if __name__ == "__main__":
    unittest.main()
