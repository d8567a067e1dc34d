"""The vehicle: rigid bodies, suspension, and the traction that holds the set speed."""
