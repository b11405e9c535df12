name: [a, b]
joints: {a: 1}
