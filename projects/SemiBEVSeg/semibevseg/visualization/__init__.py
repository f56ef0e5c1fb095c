from .bev_drawing import (EMPTY_COLOUR, INVALID_COLOUR, bev_to_display, colorize_bev, draw_bev_panel,
                          draw_comparison_panel)
from .bev_seg_visualization_hook import BEVSegVisualizationHook
from .panel_files import ensure_writable_dir, write_image_atomic
from .pipeline_panel import draw_pipeline_panel, legend_strip

__all__ = [
    'EMPTY_COLOUR', 'INVALID_COLOUR', 'bev_to_display', 'colorize_bev', 'draw_bev_panel', 'draw_comparison_panel',
    'BEVSegVisualizationHook', 'ensure_writable_dir', 'write_image_atomic', 'draw_pipeline_panel', 'legend_strip'
]
