"""The sensors the stride-level steering reads at every hand switch, with their noise.

Where did the hand grab? At a switch both hands are on the wall, so the new foothold is the
old one plus the hand-to-hand vector, which the arm kinematics give in the body frame from
the arm lengths and the sprawl, rotated into the wall's frame by the body orientation:

* the **arm motor encoders** (already on the robot: quadrature counts) give the crank
  angles and so the arm lengths (eq. 14);
* an **IMU** on the body gives its orientation theta_b against gravity (accelerometer tilt
  fused with the gyro): white noise ``imu_sigma_deg`` per sample and a constant bias
  ``imu_bias_deg``;
* an **absolute angle sensor on the sprawl output** (a magnetic encoder on an arm's worm
  wheel) gives theta_m after the gearing's backlash: white noise ``sprawl_sigma_deg`` per
  sample. The sprawl motor's encoder would not do: it is blind to the +-5 deg backlash of
  the drive, which moves the hands by centimetres (``use_motor_sprawl=True`` shows the
  difference).

While both claws hold (the claw overlap) the hand-to-hand vector is fixed on the wall, so the
robot averages its estimate over those ``samples`` control ticks: the white noise shrinks
by sqrt(samples), the bias does not.

The values are assumptions of a plausible size (a MEMS IMU with a complementary filter, a
12-bit magnetic encoder); replace them with your sensors' datasheets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gaitopt.core.errors import InputError


@dataclass
class SwitchReading:
    """What the robot measures at one hand switch (its inputs to the steering loop).

    Attributes
    ----------
    index : int
        Switch number, 1-based (even: the left hand grabbed, the end of a stride).
    tick : int
        Table row of the switch.
    t : float
        Table time, s.
    grabbed : int
        The hand that just grabbed: +1 left, -1 right.
    counts : ndarray, shape (3,)
        Encoder counts (left arm, right arm, sprawl motor), quadrature.
    theta_b : float
        IMU body orientation, rad (0 upright).
    theta_m : float
        Sprawl angle from the output sensor, rad (or from the sprawl motor's encoder with
        ``use_motor_sprawl``).
    """

    index: int
    tick: int
    t: float
    grabbed: int
    counts: np.ndarray
    theta_b: float
    theta_m: float


@dataclass
class SensorModel:
    """Noise of the steering's sensors (see the module docstring); ASSUMED values.

    Attributes
    ----------
    imu_sigma_deg : float
        IMU orientation noise, deg (1 sigma per sample, >= 0).
    imu_bias_deg : float
        IMU orientation bias, deg (constant over a run).
    sprawl_sigma_deg : float
        Sprawl output sensor noise, deg (1 sigma per sample, >= 0).
    use_motor_sprawl : bool
        Read the sprawl from the sprawl motor's encoder instead (blind to the backlash).
    seed : int
        Seed of the noise (the same seed gives the same readings).
    """

    imu_sigma_deg: float = 0.5
    imu_bias_deg: float = 0.2
    sprawl_sigma_deg: float = 0.1
    use_motor_sprawl: bool = False
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("imu_sigma_deg", "sprawl_sigma_deg", "imu_bias_deg"):
            v = getattr(self, name)
            lo = -20 if name == "imu_bias_deg" else 0
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= 20):
                raise InputError(f"{name} = {v!r} must be in [{lo}, 20] deg")
        self._rng = np.random.default_rng(self.seed)

    def read(self, index: int, tick: int, t: float, grabbed: int, counts: np.ndarray,
             theta_b: float, theta_m_output: float, theta_m_motor: float,
             samples: int = 1) -> SwitchReading:
        """A reading from the true body orientation and sprawl (rad), averaged over
        ``samples`` ticks of double support (the white noise divided by sqrt(samples))."""
        thm = theta_m_motor if self.use_motor_sprawl else theta_m_output
        sig_m = 0.0 if self.use_motor_sprawl else self.sprawl_sigma_deg
        k = math.sqrt(max(int(samples), 1))
        return SwitchReading(
            index=index, tick=tick, t=t, grabbed=grabbed, counts=np.array(counts, float),
            theta_b=float(theta_b + math.radians(self.imu_bias_deg)
                          + math.radians(self.imu_sigma_deg) / k * self._rng.normal()),
            theta_m=float(thm + math.radians(sig_m) / k * self._rng.normal()))

    def to_dict(self) -> dict:
        """The settings as a plain dict (deg)."""
        return {"imu_sigma_deg": self.imu_sigma_deg, "imu_bias_deg": self.imu_bias_deg,
                "sprawl_sigma_deg": self.sprawl_sigma_deg,
                "use_motor_sprawl": self.use_motor_sprawl, "seed": self.seed}
