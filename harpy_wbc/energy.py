r"""Electrical power of the ducted fans, and energy figures of a run.

Momentum theory gives the ideal induced power of a fan of disc area :math:`A` making thrust :math:`T`
in still air, :math:`P_{ideal} = T^{3/2} / \sqrt{2 \rho A}`; the fan draws :math:`P_{ideal} / FM`
(figure of merit, ``thruster.figure_of_merit``), at most what the ESC passes,
``esc_current_limit * esc_voltage`` (100 A at 33.6 V = 3.36 kW). For Harpy's 80 mm duct at 53 N this
cap binds: about 3.4 kW per fan at full thrust.
"""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.model.parameters import HarpyParameters


def fan_power(thrust, params: HarpyParameters) -> np.ndarray:
    """Electrical power (W) one fan draws for ``thrust`` (N), elementwise."""
    t = params.thruster
    area = math.pi * (0.5 * params.geometry.duct_diameter) ** 2
    ideal = np.maximum(np.asarray(thrust, dtype=float), 0.0) ** 1.5 / math.sqrt(2.0 * t.air_density * area)
    return np.minimum(ideal / t.figure_of_merit, t.esc_current_limit * t.esc_voltage)


def thrust_energy(times, thrust, params: HarpyParameters) -> float:
    """Energy (J) the fans draw over a run: ``times`` (s, n), ``thrust`` (N, n x fans), trapezoid rule."""
    power = fan_power(thrust, params).sum(axis=1)
    return float(np.trapezoid(power, times)) if len(times) > 1 else 0.0
