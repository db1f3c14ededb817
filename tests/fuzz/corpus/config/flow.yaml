fit: {mode: full, point_budget: 800, loss: huber}
grasp:
  weights: {centre: 1, view: 0.5}
