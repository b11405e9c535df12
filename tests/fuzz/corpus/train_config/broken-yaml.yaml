model: {arch: ginnet
  - : :
