"""Fingers shaped by the part: stage 1 of the Skin Model Shape (SMS) pipeline
(``stage1``: the worst-case mesh, the envelope over the pose uncertainty and the (B, t)
selection) and the rigid finger with its conformal insert cut by the envelope, or the
nominal-cut finger (``insert``)."""
