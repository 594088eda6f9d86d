"""The web viewer of a model: a static page (three.js, vendored and bundled) that opens from file://."""

from pipeline.viewer.page import PAGE_FILES, THREE_VERSION, ViewerOptions, viewer_meta, write_viewer
from pipeline.viewer.serve import ViewerServer

__all__ = ["PAGE_FILES", "THREE_VERSION", "ViewerOptions", "ViewerServer", "viewer_meta", "write_viewer"]
