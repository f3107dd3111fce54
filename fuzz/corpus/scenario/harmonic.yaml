leader: {type: harmonic, x: {terms: [{fn: sin, amp: 1, omega: 2}]}}
obstacles: [{type: cylinder, axis: [5, 5], radius: 1, bottom: 0, top: 9}]
