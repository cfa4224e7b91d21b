"""The running robot: the studio controller, the 30 Hz control loop, trajectory playback and
mocap feedback. No viser and no HTTP here: the studio and the REST API both drive it.

Modules:
    controller: the live studio's state and actions (:class:`StudioController`).
    control_loop: the fixed-rate loop, target -> warm-started IK -> safety -> device.
    collision_guard: the scene check every tendon command passes before it is sent.
    playback, playback_handle: tendon trajectory playback, and a playback as its panel sees it.
    pose_feedback_loop: closed-loop tracking from mocap poses.
    way_to_pose: the way to a pose (retraction or tendon line), checked before it plays.
    target_reach: whether the tip can reach a target, and the nearest point if not.
    kernel_preload: an IK method's kernels loaded off the control-loop thread.
    port: what the HTTP layer may ask of the live studio.
"""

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
