# The world node's contact state: whether the robot touches an obstacle, and how many
# collisions (contact onsets) there have been since start-up or the last reset.
Header header
bool in_contact
string touching      # name of the solid touched ("wall" for map walls), empty when none
uint32 collisions
