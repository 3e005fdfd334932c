min
 [ x^2 - y^2 ] / 2
st
 c1: x - y = 0
 c2: [ x^2 + y^2 ] >= 1
bounds
 x free
 y free
bin
 z
end
