"""Parameter studies built on the gust-response simulation, and the reference figures."""

from .response import (FrequencyResponse, SpeedResponse, SweepResponse, frequency_response,
                       frequency_responses, response_vs_speed, responses_vs_speed,
                       sweep_response, sweep_responses)

__all__ = ["FrequencyResponse", "SpeedResponse", "SweepResponse", "frequency_response",
           "frequency_responses", "response_vs_speed", "responses_vs_speed", "sweep_response",
           "sweep_responses"]
