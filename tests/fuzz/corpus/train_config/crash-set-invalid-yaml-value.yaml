#--set train.epochs=[1, 2
model: {arch: ginnet}
