"""Contact laws: wheel-rail (Hertz, creep, flange) and the pinion-rack mesh force."""
