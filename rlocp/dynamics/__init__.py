"""Model/dynamics layer: numeric Pinocchio and the bridge's symbolic Functions, one definition."""
