"""A prior vocabulary of everyday object names (household, kitchen, office, tools, toys).

A learn command names an object the store does not know yet, so no hotword can help the
recognizer hear it; these names are the candidates a misheard name is rescored against
("hand rush" -> "hair brush"). A name outside this list is still accepted when the audio says
it more clearly than any listed name (graspdiagram.language.rescore). The list was written by
hand from general knowledge of household objects, after the voice bench's dev-seen set, whose
learn names it holds (that set is development data only, docs/evaluation.md); the eval set's
unlisted names must never be added (tests/test_voice_sets.py).
"""

from __future__ import annotations

from functools import lru_cache

_NAMES = """
# kitchen and tableware
apple
avocado
baking tray
banana
basket
bottle
bottle opener
bowl
bread
bread knife
butter knife
can
can opener
carrot
cereal box
cheese grater
chopping board
chopsticks
coffee cup
coffee mug
coffee pot
colander
cookie jar
cork
corkscrew
cucumber
cup
cutting board
dish
dish brush
dish soap
egg
egg carton
fork
frying pan
garlic press
glass
grater
ice cream scoop
jar
jug
juice box
kettle
kitchen knife
knife
ladle
lemon
lid
lime
lunch box
measuring cup
measuring spoon
milk carton
mixing bowl
mug
napkin
onion
orange
oven mitt
pan
pear
pepper grinder
pepper shaker
pitcher
plastic cup
plate
pot
potato
rolling pin
salt shaker
saucepan
saucer
soda can
soup bowl
spatula
spoon
sugar bowl
tablespoon
tea bag
tea cup
teapot
teaspoon
thermos
tin can
toaster
tomato
tongs
tray
tumbler
vase
water bottle
whisk
wine glass
wooden spoon
yogurt cup
# tools and hardware
allen key
axe
bolt
brush
bucket
chisel
clamp
drill
duct tape
extension cord
file
flashlight
glove
glue gun
hacksaw
hammer
hand saw
hex key
level
mallet
measuring tape
nail
nut
paint brush
paint roller
pipe
pliers
power drill
putty knife
rope
ruler
sandpaper
saw
scraper
screw
screwdriver
shovel
socket wrench
soldering iron
spanner
spirit level
staple gun
tape
tape measure
torch
trowel
utility knife
vice grip
washer
wire
wire cutter
wrench
zip tie
# office and school
book
binder
calculator
clipboard
crayon
envelope
eraser
folder
glue stick
highlighter
hole punch
index card
ink pen
keyboard
laptop
letter opener
magnifying glass
marker
notebook
notepad
paper clip
paper weight
pen
pencil
pencil case
pencil sharpener
post it note
protractor
rubber band
rubber stamp
scissors
sharpie
sticky note
stapler
tape dispenser
thumb tack
whiteboard marker
# electronics
battery
camera
charger
computer mouse
controller
earbuds
game controller
hard drive
headphones
headset
light bulb
microphone
mouse
phone
power bank
remote
remote control
router
smartphone
smart watch
speaker
tablet
usb cable
usb stick
watch
webcam
# bathroom and personal care
comb
conditioner
cotton swab
deodorant
face cloth
floss
hair brush
hair dryer
hairbrush
hand cream
lipstick
lotion
mirror
mouthwash
nail clippers
nail file
perfume
razor
shampoo
shaving cream
soap
soap bar
soap dish
sponge
sunscreen
tissue
tissue box
toilet paper
toothbrush
toothpaste
towel
tweezers
# household
alarm clock
ashtray
bag
ball of yarn
blanket
broom
candle
candle holder
clothes peg
clothespin
coaster
coat hanger
cushion
doorstop
dustpan
feather duster
flower pot
hanger
key
key ring
keys
lamp
light switch
lighter
lint roller
match box
matches
mop
padlock
paper towel
photo frame
picture frame
pillow
plant pot
plunger
scrub brush
sewing kit
spray bottle
stool
thimble
thread
trash bag
umbrella
wallet
watering can
# clothing and accessories
backpack
baseball cap
belt
boot
bracelet
cap
glasses
gloves
handbag
hat
necklace
purse
reading glasses
ring
scarf
shoe
slipper
sock
sunglasses
tie
# toys and sports
action figure
ball
balloon
baseball
baseball bat
basketball
block
building block
chess piece
dice
doll
football
frisbee
golf ball
hockey puck
jump rope
kite
lego brick
marble
ping pong ball
puzzle piece
racket
rubber duck
skateboard
soccer ball
soft toy
spinning top
squash ball
stuffed animal
teddy bear
tennis ball
tennis racket
toy
toy car
toy robot
toy train
water gun
yo yo
# food and groceries
biscuit
candy bar
chocolate bar
cookie
cracker
granola bar
muffin
peach
pepper
plum
sandwich
tangerine
# lab and medical
beaker
bandage
pill bottle
syringe
test tube
thermometer
petri dish
pipette
# garden and outdoor
flower
garden hose
pine cone
rake
seed packet
stone
watering hose
"""


@lru_cache(maxsize=1)
def object_vocabulary() -> tuple[str, ...]:
    """The names, lower case, without duplicates, in the order written."""
    names = (line.strip().lower() for line in _NAMES.splitlines())
    return tuple(dict.fromkeys(n for n in names if n and not n.startswith("#")))


def normalise_name(name: str) -> str:
    """Lower case, words of letters and digits only ("Pizza-Cutter!" -> "pizza cutter")."""
    return " ".join("".join(ch if ch.isalnum() else " " for ch in name.lower()).split())


@lru_cache(maxsize=1)
def _listed() -> frozenset[str]:
    return frozenset(normalise_name(n) for n in object_vocabulary())


def is_listed(name: str) -> bool:
    """True when `name` (case and punctuation aside) is one of the vocabulary's names."""
    return normalise_name(name) in _listed()
