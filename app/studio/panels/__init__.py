"""The studio's GUI panels, one file each; every panel gets a :class:`StudioContext`."""

from app.studio.panels.centreline import CentrelinePanel
from app.studio.panels.feedback import FeedbackPanel
from app.studio.panels.grow import GrowPanel
from app.studio.panels.paths import PathsPanel
from app.studio.panels.workspace import WorkspacePanel

__all__ = ["CentrelinePanel", "FeedbackPanel", "GrowPanel", "PathsPanel", "WorkspacePanel"]
