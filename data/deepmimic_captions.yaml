# Captions for the built-in dataset (padl/data/default), written for padl.
# Rebuild: see padl/data/default/ATTRIBUTION.md.
backflip:
  - do a backflip
  - jump up and flip over backwards
  - a standing back somersault
cartwheel:
  - do a cartwheel
  - turn sideways over the hands and land on the feet
  - a cartwheel to the side
crawl:
  - crawl forward on hands and knees
  - crawl along the ground
  - move forward on all fours
dance_a:
  - dance
  - a cheerful dance with swaying arms
  - dance in place and wave the arms
dance_b:
  - dance energetically
  - a lively dance with big arm swings
  - groove to the music
dance_spin:
  - spin around while dancing
  - a dance turn on one foot
  - pirouette
getup_facedown:
  - get up from lying face down
  - push up off the floor and stand up
  - rise from the ground after falling on the belly
getup_faceup:
  - get up from lying on the back
  - stand up after falling backwards
  - sit up and rise to the feet
jog:
  - jog forward
  - a light jog
  - run at an easy pace
jump:
  - jump forward
  - leap ahead with both feet
  - a big forward jump
kick:
  - kick
  - a front kick with the right leg
  - kick forward
punch:
  - punch
  - throw a punch with the right arm
  - strike forward with the fist
roll:
  - roll forward
  - a forward roll on the ground
  - tumble forward and come back up
run:
  - run forward
  - sprint
  - run fast
sideflip:
  - do a side flip
  - flip sideways in the air
  - an aerial side somersault
spin:
  - spin in place
  - turn around on the spot
  - a full turn
spinkick:
  - spin kick
  - a spinning roundhouse kick
  - turn and kick high
stealthy_walk:
  - sneak forward
  - walk stealthily
  - tiptoe forward quietly
walk:
  - walk forward
  - a relaxed walk
  - stroll ahead
  - walk at a normal pace
zombie_walk:
  - walk like a zombie
  - shamble forward with arms stretched out
  - stagger forward slowly
