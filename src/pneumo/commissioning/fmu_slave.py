"""The part of the generated FMU slave's source that the FMI 2.0 and 3.0 templates share."""

#: the slave's loading and stepping, the same in the FMI 2.0 and 3.0 templates (a part of
#: their source, braces doubled for ``str.format``): the scenario is loaded with the
#: parameters' values when initialisation ends, and each step advances the plant with
#: the inputs that changed; the template ends ``do_step`` (FMI 3.0 also keeps the time)
SLAVE_STEPPING = '''    def _load(self):
        if self._plant is None:
            import pneumo

            scenario = Path(self.resources) / "scenario.toml"
            overrides = [f"{{key}}={{self._p[key]!r}}{{suffix}}"
                         for key, _, _, suffix in PARAMETERS]
            self._plant = pneumo.load(str(scenario), overrides).plant(
                follow_schedule=bool(self.follow_schedule))
            self._y = self._plant.read()

    def exit_initialization_mode(self):
        self._load()

    def do_step(self, current_time, step_size):
        self._load()
        changed = {{k: v for k, v in self._u.items() if v != self._given[k]}}
        self._given.update(changed)
        self._y = self._plant.advance_to(current_time + step_size, changed or None)
'''
