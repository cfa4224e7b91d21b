"""The running robot: the studio controller, the 30 Hz control loop, trajectory playback and
mocap feedback. No viser and no HTTP here: the studio and the REST API both drive it."""

from app.live.control_loop import ControlFrame, ControlLoop
from app.live.controller import StudioController
from app.live.playback import TrajectoryPlayback
from app.live.playback_handle import PlaybackHandle, PlaybackPhase
from app.live.port import StudioPort
from app.live.pose_feedback_loop import PoseFeedbackLoop, mismatched_truth

__all__ = [
    "ControlFrame",
    "ControlLoop",
    "PlaybackHandle",
    "PlaybackPhase",
    "PoseFeedbackLoop",
    "StudioController",
    "StudioPort",
    "TrajectoryPlayback",
    "mismatched_truth",
]
