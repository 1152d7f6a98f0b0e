"""Offline training: data from random references and the teacher law, domain randomisation, BPTT trainer, its settings and the ``train`` command (pure, no ROS)."""
