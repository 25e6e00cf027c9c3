clips:
- id: backflip
  file: backflip.npz
  captions:
  - do a backflip
  - jump up and flip over backwards
  - a standing back somersault
  weight: 1.0
  loop: true
  mirror: true
- id: cartwheel
  file: cartwheel.npz
  captions:
  - do a cartwheel
  - turn sideways over the hands and land on the feet
  - a cartwheel to the side
  weight: 1.0
  loop: true
  mirror: true
- id: crawl
  file: crawl.npz
  captions:
  - crawl forward on hands and knees
  - crawl along the ground
  - move forward on all fours
  weight: 1.0
  loop: true
  mirror: true
- id: dance_a
  file: dance_a.npz
  captions:
  - dance
  - a cheerful dance with swaying arms
  - dance in place and wave the arms
  weight: 1.0
  loop: true
  mirror: true
- id: dance_b
  file: dance_b.npz
  captions:
  - dance energetically
  - a lively dance with big arm swings
  - groove to the music
  weight: 1.0
  loop: true
  mirror: true
- id: dance_spin
  file: dance_spin.npz
  captions:
  - spin around while dancing
  - a dance turn on one foot
  - pirouette
  weight: 1.0
  loop: true
  mirror: true
- id: getup_facedown
  file: getup_facedown.npz
  captions:
  - get up from lying face down
  - push up off the floor and stand up
  - rise from the ground after falling on the belly
  weight: 1.0
  loop: false
  mirror: true
- id: getup_faceup
  file: getup_faceup.npz
  captions:
  - get up from lying on the back
  - stand up after falling backwards
  - sit up and rise to the feet
  weight: 1.0
  loop: false
  mirror: true
- id: jog
  file: jog.npz
  captions:
  - jog forward
  - a light jog
  - run at an easy pace
  weight: 1.0
  loop: true
  mirror: true
  turn_rates_deg_s:
  - -30.0
  - -15.0
  - 15.0
  - 30.0
- id: jump
  file: jump.npz
  captions:
  - jump forward
  - leap ahead with both feet
  - a big forward jump
  weight: 1.0
  loop: true
  mirror: true
- id: kick
  file: kick.npz
  captions:
  - kick
  - a front kick with the right leg
  - kick forward
  weight: 1.0
  loop: false
  mirror: true
- id: punch
  file: punch.npz
  captions:
  - punch
  - throw a punch with the right arm
  - strike forward with the fist
  weight: 1.0
  loop: false
  mirror: true
- id: roll
  file: roll.npz
  captions:
  - roll forward
  - a forward roll on the ground
  - tumble forward and come back up
  weight: 1.0
  loop: true
  mirror: true
- id: run
  file: run.npz
  captions:
  - run forward
  - sprint
  - run fast
  weight: 1.0
  loop: true
  mirror: true
  turn_rates_deg_s:
  - -30.0
  - -15.0
  - 15.0
  - 30.0
- id: sideflip
  file: sideflip.npz
  captions:
  - do a side flip
  - flip sideways in the air
  - an aerial side somersault
  weight: 1.0
  loop: true
  mirror: true
- id: spin
  file: spin.npz
  captions:
  - spin in place
  - turn around on the spot
  - a full turn
  weight: 1.0
  loop: true
  mirror: true
- id: spinkick
  file: spinkick.npz
  captions:
  - spin kick
  - a spinning roundhouse kick
  - turn and kick high
  weight: 1.0
  loop: true
  mirror: true
- id: stealthy_walk
  file: stealthy_walk.npz
  captions:
  - sneak forward
  - walk stealthily
  - tiptoe forward quietly
  weight: 1.0
  loop: true
  mirror: true
  turn_rates_deg_s:
  - -20.0
  - -10.0
  - 10.0
  - 20.0
- id: walk
  file: walk.npz
  captions:
  - walk forward
  - a relaxed walk
  - stroll ahead
  - walk at a normal pace
  weight: 1.0
  loop: true
  mirror: true
  turn_rates_deg_s:
  - -30.0
  - -15.0
  - 15.0
  - 30.0
- id: zombie_walk
  file: zombie_walk.npz
  captions:
  - walk like a zombie
  - shamble forward with arms stretched out
  - stagger forward slowly
  weight: 1.0
  loop: true
  mirror: true
  turn_rates_deg_s:
  - -30.0
  - -15.0
  - 15.0
  - 30.0
