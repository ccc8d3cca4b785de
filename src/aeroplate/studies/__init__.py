"""The reference figures F2-F10 (:mod:`.figures`, :mod:`.reproduce`); the response studies
they are built on live in :mod:`aeroplate.analyses.response` and are re-exported here."""

from ..analyses.response import (FrequencyResponse, SpeedResponse, SweepResponse,
                                 frequency_response, frequency_responses, response_vs_speed,
                                 responses_vs_speed, sweep_response, sweep_responses)

__all__ = ["FrequencyResponse", "SpeedResponse", "SweepResponse", "frequency_response",
           "frequency_responses", "response_vs_speed", "responses_vs_speed", "sweep_response",
           "sweep_responses"]
