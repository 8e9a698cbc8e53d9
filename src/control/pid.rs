pub struct PidBlimp;
pub struct PidTurtle;
