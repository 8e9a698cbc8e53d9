pub struct HinfBlimp;
pub struct HinfTurtle;
