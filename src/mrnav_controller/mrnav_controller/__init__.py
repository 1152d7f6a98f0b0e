"""MERNN (modified Elman recurrent network) trajectory-tracking controller: network, trainer, track command and controller node."""
