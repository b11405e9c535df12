augment:
  preset: [a]
