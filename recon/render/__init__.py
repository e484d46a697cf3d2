"""Rendering: differentiable silhouettes and depth maps for fitting, shaded pictures for
reports.

``render_meshes`` renders each mesh into its own layer (soft silhouette, depth with
gradients, face ids, coverage); ``scene_visibility`` picks the front mesh per pixel;
``shade`` and ``scene_views`` make Lambert-shaded pictures (overlay, side and top views).
Importing this package starts nothing: warp kernels compile on first use.
"""

from recon.render.differentiable import project, render_meshes, scene_visibility
from recon.render.settings import RenderOutput, RenderSettings, Visibility
from recon.render.shaded import ShadedOutput, shade
from recon.render.views import fit_view, scene_views

__all__ = ["RenderOutput", "RenderSettings", "ShadedOutput", "Visibility", "fit_view",
           "project", "render_meshes", "scene_visibility", "scene_views", "shade"]
