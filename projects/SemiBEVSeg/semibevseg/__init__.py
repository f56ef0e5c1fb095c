"""SemiBEVSeg: semi-supervised monocular BEV semantic segmentation (OpenMMLab plugin)."""
