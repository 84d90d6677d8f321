mission: {duration_s: 1.0e12}
