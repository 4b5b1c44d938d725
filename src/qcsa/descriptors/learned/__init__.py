"""Learned global descriptors in plain PyTorch on the CPU: OverlapTransformer, LoGG3D-Net, MinkLoc3Dv2.

``descriptor`` holds the :class:`~qcsa.descriptors.Descriptor` wrappers the
registry names; ``training`` trains a network on the synthetic training
sequences when no released checkpoint is configured.
"""
