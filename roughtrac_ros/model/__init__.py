"""The thesis's prediction chain as plain numpy/scipy: profile → PSD → envelope → response → traction.

No module in this package imports ROS.
"""

from .envelope import Envelope
from .errors import RoughtracError
from .response import FrequencyBand
from .road import PowerLawRoad, SineRoad, SmoothRoad, TabulatedRoad
from .traction import OperatingPoint, Prediction, predict
from .tyre import Tyre

__all__ = [
    "Envelope",
    "FrequencyBand",
    "OperatingPoint",
    "PowerLawRoad",
    "Prediction",
    "RoughtracError",
    "SineRoad",
    "SmoothRoad",
    "TabulatedRoad",
    "Tyre",
    "predict",
]
