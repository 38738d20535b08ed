"""Statically typed node parameters that still take a whole number for a
double, as a user types it.

Every double parameter of the project's nodes is declared with its type and
``dynamic_typing`` off (REP 103 values in SI units, a descriptor with the
unit): ``ros2 param set /x_drive x.umax_v 10`` must leave a double, not turn
the parameter into an integer. YAML reads ``10`` as an integer, so a whole
number is taken as the double it means: in a parameter file or ``-p`` at
start-up (the override is converted before the declaration checks its
type) and in ``ros2 param set``/``load`` at run time (a pre-set callback
converts it before the type check). Any other type is refused by rclpy
with "Wrong parameter type".

A number written without a decimal point in exponent form reaches a node
as a string: YAML 1.1 (PyYAML) reads ``5e-05`` and ``1e-5`` as strings, and
rclpy's ``parameter_dict_from_yaml_file`` (``ros2 param load``) turns every
value back into text and guesses its type again, so a preset's
``path_tol_m: 5.0e-5`` arrives as the string ``'5e-05'``. A string that is
a number is therefore taken as that double too; any other string is not.
"""

from __future__ import annotations

from rclpy.parameter import Parameter


def _as_double(p: Parameter) -> Parameter:
    if p.type_ == Parameter.Type.INTEGER:
        return Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
    if p.type_ == Parameter.Type.STRING:
        try:
            return Parameter(p.name, Parameter.Type.DOUBLE, float(p.value.strip()))
        except ValueError:
            return p  # refused by the type check, as it should be
    return p


def accept_whole_numbers_for_doubles(node, names) -> None:
    """Call before declaring ``names`` (double parameters) on ``node``."""
    names = set(names)
    # rclpy keeps the command line's and the parameter files' values here until each is declared
    overrides = node._parameter_overrides
    for n in names & set(overrides):
        overrides[n] = _as_double(overrides[n])

    def pre_set(params):
        return [_as_double(p) if p.name in names else p for p in params]

    node.add_pre_set_parameters_callback(pre_set)
