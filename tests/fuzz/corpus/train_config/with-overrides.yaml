#--set train.epochs=2
#--set optim.lr=3e-4
#--set data.root=datasets/cornell
model:
  arch: ginnet
data:
  root: ../shared/data/cornell
