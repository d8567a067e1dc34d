"""The coupled vehicle-track-mesh system, its equilibrium, linearisation and time integration."""
