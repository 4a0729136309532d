"""The composition root: the `sleevelink` command, `up`, `status`, `estop`, `router`,
the field day, the benches and the fleet view. The only code that knows every service."""
