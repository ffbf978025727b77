//! Perception: calibration, segmentation, dense semantic fusion, cropping, ray-cast candidates, ICP, pose selection.
