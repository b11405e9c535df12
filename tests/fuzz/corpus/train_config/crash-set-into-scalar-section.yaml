#--set augment.flip=true
augment: reference
