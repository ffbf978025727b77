"""Training of the SegICP-DSR segmentation network (SegNet-style encoder-decoder, optional adversarial term)."""
