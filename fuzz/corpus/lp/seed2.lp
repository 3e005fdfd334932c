Minimize
 obj: x + y
Subject To
 x + y >= 1
 -x + y <= 2
Bounds
 x <= 10
End
