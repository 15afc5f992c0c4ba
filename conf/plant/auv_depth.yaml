# Paper eq. 4: rudder angle to depth, coefficients highest power first.
num: [0.3559, 5.226, 35.2459]
den: [1.0, 10.0997, 8.3879, 0.0, 0.0]
# Multiplicative deviations (fractions): gain scales num, den_sK scales the s^K coefficient of den.
deviation:
  gain: 0.0
  den_s3: 0.0
  den_s2: 0.0
