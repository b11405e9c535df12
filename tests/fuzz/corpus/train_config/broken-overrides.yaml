#--set train.epochs=[1, 2
#--set nodot=1
#--set a.b.c=1
model: {arch: ginnet, input_channels: 5}
