model:
  arch: ginnet
  bogus: 1
train: [1, 2]
augment: {preset: reference, zoom: [0.5]}
