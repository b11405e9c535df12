data:
  root: x
augment:
  preset: none
  zoom: [0.5, 1.0]
