\ a small MIQP
Maximize
 obj: 3 x + 2 y - 4 b + [ - 2 x ^ 2 - 2 x * y - 2 y^2 ] / 2
Subject To
 cap: x + y <= 4
 low: x - y >= -1
 c3: x + 2 y
     + 3 b = 2.5e0
 q1: x + [ x^2 + y^2 ] <= 4
 ind: b = 1 -> x + y <= 3
Bounds
 0 <= x <= 3
 y free
 -inf <= z <= 5
 w >= -2
Binaries
 b
End
