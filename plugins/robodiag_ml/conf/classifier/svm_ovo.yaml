# Paper 001 §3.2.3: standardisation + SVC one-vs-one (p(p-1)/2 pair classifiers, max wins).
name: svm_ovo
C: 10.0
kernel: rbf
gamma: scale
