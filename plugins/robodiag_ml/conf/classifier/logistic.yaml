# standardisation + multinomial logistic regression
name: logistic
C: 1.0
max_iter: 2000
