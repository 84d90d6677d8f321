type: banana
bounds: [-10, 10, -10, 10]
