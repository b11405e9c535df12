augment:
  ? [k]
  : 1
