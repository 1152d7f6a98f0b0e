"""The MERNN itself: network and policy (Eqs. 7-11), input features (Eq. 6) and the model file (pure, no ROS)."""
