robot: not XML at all
